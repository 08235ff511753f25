# The 4- and 5-finger models' data, three times `cpu-many`'s training objects (120 at 3 scales: 360 instances
# per hand against 120). `cpu-many` gave the 4- and 5-finger chains 105 (allegro) and 97 (shadow) training
# samples with a verified positive, a few-sample fit (docs/design-notes.md, "Known gaps"); this build is the
# first thing to change before training them again. Its 10 test objects are `cpu-many`'s (and `cpu`'s), so
# the two builds' test cases are the same. Everything else is `cpu-many`'s.
name: cpu-many-wide
out: data/dataset/cpu-many-wide
seed: 0
train_objects: 120
test_objects: 10
scales: [1, 2, 3]
train_hands: [allegro, shadow]
held_out_hands: []
procedural_count: 0
procedural_stream: 0
procedural_per_instance: 0
test_with_train_hands: true
max_pairs: 12000
max_triplets: 12000
checks_per_pair: 144
valid_cap: 64
audit_per_pair: 16
proposals_per_pair: 384
proposal_check_share: 0.75
proposal_configs: 256
hands_per_unit: 1
range_samples: 2000
oracle_batch: 256
