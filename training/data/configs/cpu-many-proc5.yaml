# More 5-finger procedural samples for the 5-finger chain, trained beside `cpu-many-proc` (a PSSN config's
# `dataset` may name several builds, comma-separated). In `cpu-many-proc` the many-finger family's 5-finger
# hands gave 175 positives over 123 (instance, hand) pairs: 1.3 % of checked sets valid, 3.5 % of their
# own proposals and none of the heuristic sets. Here: `cpu-many-proc`'s 40 training objects at its 3 scales,
# four of 320 procedural 5-finger grippers of the same family (stream 100, seeds 0-319: the first 160 are
# `cpu-many-proc`'s) per instance, and every oracle check on the hand's own proposals and closing sweeps.
# No test instances: the chain is chosen on `cpu-many-wide`'s test split; the held-out real hands are
# measured on their own builds and never here.
name: cpu-many-proc5
out: data/dataset/cpu-many-proc5
seed: 0
train_objects: 40
test_objects: 0
scales: [1, 2, 3]
train_hands: []
held_out_hands: []
procedural_count: 320
procedural_stream: 100
procedural_per_instance: 4
procedural_fingers: [5]
test_with_train_hands: false
max_pairs: 12000
max_triplets: 12000
checks_per_pair: 144
valid_cap: 64
audit_per_pair: 16
proposals_per_pair: 384
proposal_check_share: 1.0
proposal_configs: 256
hands_per_unit: 1
range_samples: 2000
oracle_batch: 256
