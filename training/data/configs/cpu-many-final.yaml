# The 4- and 5-finger final test: the allegro and the Shadow on `cpu-final`'s 37 test objects (none of them in
# `cpu-many` or `cpu-many-wide`, whose 10 test objects are `cpu`'s), at the same 3 scales (111 instances per
# hand). The 4- and 5-finger candidates are chosen on `cpu-many-wide`'s test cases; this build only reports
# the chosen models and the baseline (benchmarks/accuracy.py --dataset data/dataset/cpu-many-final), never
# chooses between them. No training instances. Every other setting is `cpu-many-wide`'s.
name: cpu-many-final
out: data/dataset/cpu-many-final
seed: 0
train_objects: 0
test_objects: 37
object_phase: 3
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
