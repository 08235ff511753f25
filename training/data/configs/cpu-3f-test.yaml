# More test cases for the 3-finger network (issue 10): the `cpu` build's 10 test objects give 28-30 cases
# per hand, whose Top1 has a 95 % interval of about +-18 points, wider than every difference measured
# between 3-finger candidates. 37 test objects at the same 3 scales (111 instances; 37 evenly spaced ids
# hold `cpu`'s 10, since 36 is a multiple of 9), the three catalog 3-finger training hands on them
# (held-out objects) and the held-out shadow-3f; no training instances.
# Every other setting is `cpu`'s: measure a chain with benchmarks/accuracy.py --dataset data/dataset/cpu-3f-test.
name: cpu-3f-test
out: data/dataset/cpu-3f-test
seed: 0
train_objects: 0
test_objects: 37
scales: [1, 2, 3]
train_hands: [allegro-3f, robotiq-3f, jaco-3f]
held_out_hands: [shadow-3f]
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
hands_per_unit: 4
range_samples: 2000
oracle_batch: 256
