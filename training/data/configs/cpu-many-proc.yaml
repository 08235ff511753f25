# The 4- and 5-finger chains' data with more than one hand per finger count: `cpu-many`'s objects, scales and
# split, the allegro and the Shadow, and on each training instance two of 160 procedural grippers of the
# many-finger family (stream 100: a thumb opposing a row of 3 or 4 fingers, unigrasp/hands/sources/procedural.py),
# so each 4- and 5-finger stage learns from many hands, as the 3-finger chain does. Test instances carry the
# allegro and the Shadow (`cpu-many`'s test cases); the held-out real hands are measured on their own build
# (`cpu-many-heldout`) and never here.
name: cpu-many-proc
out: data/dataset/cpu-many-proc
seed: 0
train_objects: 40
test_objects: 10
scales: [1, 2, 3]
train_hands: [allegro, shadow]
held_out_hands: []
procedural_count: 160
procedural_stream: 100
procedural_per_instance: 2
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
