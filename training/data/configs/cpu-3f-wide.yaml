# More data for the 3-finger network (issue 10): three times the `cpu` build's training objects, the
# three catalog 3-finger training hands and 3-finger procedural grippers only (of 400: about 160), every
# other setting as `cpu`. No test instances: a chain trained on it is measured on `cpu`'s test split, the
# same cases as the shipped model (benchmarks/accuracy.py --dataset data/dataset/cpu).
name: cpu-3f-wide
out: data/dataset/cpu-3f-wide
seed: 0
train_objects: 120
test_objects: 0
scales: [1, 2, 3]
train_hands: [allegro-3f, robotiq-3f, jaco-3f]
held_out_hands: []
procedural_count: 400
procedural_stream: 0
procedural_per_instance: 4
procedural_fingers: [3]
test_with_train_hands: true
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
