# Seconds, for the tests: 3 instances, 2 real + 2 procedural training hands, 1 held-out hand.
name: tiny
out: data/dataset/tiny
seed: 0
train_objects: 2
test_objects: 1
scales: [2]
train_hands: [panda-hand, jaco-3f]
held_out_hands: [robotiq-2f-85]
procedural_count: 4
procedural_stream: 0
procedural_per_instance: 2
test_with_train_hands: true
max_pairs: 3000
max_triplets: 3000
checks_per_pair: 24
valid_cap: 16
audit_per_pair: 8
proposals_per_pair: 48
proposal_check_share: 0.5
hands_per_unit: 2
range_samples: 500
oracle_batch: 256
workers: 2
