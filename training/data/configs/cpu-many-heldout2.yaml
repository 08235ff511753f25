# The held-out TIAGo Hey5 hand (unigrasp/hands/sources/heldout.py, added in session 27 after the other held-out
# hands had been measured; loaded as an upload is, with default options) on `cpu-many-final`'s 37 test
# objects at its 3 scales, beside that build's allegro and Shadow rows. Report only (benchmarks/accuracy.py, the
# U rows): no model, threshold or setting is chosen on it. `train_hands` is `cpu-many-final`'s for the record; no
# instance carries them (test_with_train_hands: false, no training objects). Every other setting is `cpu-many-final`'s.
name: cpu-many-heldout2
out: data/dataset/cpu-many-heldout2
seed: 0
train_objects: 0
test_objects: 37
object_phase: 3
scales: [1, 2, 3]
train_hands: [allegro, shadow]
held_out_hands: [tiago-hand]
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
hands_per_unit: 1
range_samples: 2000
oracle_batch: 256
