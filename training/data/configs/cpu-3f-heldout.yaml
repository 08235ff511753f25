# The held-out 3-finger hand from another robot description (unigrasp/hands/sources/heldout.py: the Unitree G1's
# Dex3-1 right hand, cut out of example-robot-data's G1 at its palm link, otherwise loaded with default options)
# on `cpu-final`'s 37 test objects at its 3 scales, beside that build's rows. Report only (benchmarks/accuracy.py,
# the U rows): no model, threshold or setting is chosen on it. `train_hands` is `cpu-final`'s for the record; no
# instance carries them (test_with_train_hands: false, no training objects). Every other setting is `cpu-final`'s.
name: cpu-3f-heldout
out: data/dataset/cpu-3f-heldout
seed: 0
train_objects: 0
test_objects: 37
object_phase: 3
scales: [1, 2, 3]
train_hands: [allegro-3f, panda-hand, wsg-50, pr2-gripper, robotiq-2f-140, robotiq-3f, jaco-3f]
held_out_hands: [g1-dex3-hand]
procedural_count: 0
procedural_stream: 0
procedural_per_instance: 0
test_with_train_hands: false
max_pairs: 12000
max_triplets: 12000
checks_per_pair: 144
valid_cap: 64
audit_per_pair: 16
proposals_per_pair: 384
proposal_check_share: 0.75
proposal_configs: 256
hands_per_unit: 4
range_samples: 2000
oracle_batch: 256
