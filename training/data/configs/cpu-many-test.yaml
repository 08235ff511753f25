# A larger choosing build for the 4- and 5-finger models (issue 10): `cpu-many-wide`'s test split has 10 objects,
# 26-30 cases per hand, too few to tell the candidates apart (session 32: the allegro's on-policy network could not
# be chosen on 30 cases). These are `cpu-3f-test`'s 37 test objects (phase 0: they hold `cpu-many-wide`'s 10) at
# the same 3 scales, the allegro and the Shadow on them; no training instances. None of them is in
# `cpu-many-final` (phase 3), which still only reports. Every other setting is `cpu-many-wide`'s.
name: cpu-many-test
out: data/dataset/cpu-many-test
seed: 0
train_objects: 0
test_objects: 37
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
