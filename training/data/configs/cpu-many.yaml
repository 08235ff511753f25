# The 4- and 5-finger models' data (allegro, shadow): the same objects, scales and split as `cpu`, a
# separate build because no 2- or 3-finger network trains on it and its oracle checks cost more (5-finger
# IK and collision). No procedural family has 4 or 5 fingers and the catalog has one hand of each count,
# so there is no held-out 4- or 5-finger hand: test instances carry the training hands on held-out objects.
name: cpu-many
out: data/dataset/cpu-many
seed: 0
train_objects: 40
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
