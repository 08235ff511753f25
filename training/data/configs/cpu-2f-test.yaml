# More test cases for the 2-finger network (issue 10), as `cpu-3f-test` for 3 fingers: the `cpu` build's 10 test
# objects give 24-28 cases per hand. These are `cpu-3f-test`'s 37 test objects (they hold `cpu`'s 10) at the same
# 3 scales, the four catalog 2-finger training hands on them (held-out objects) and the three held-out 2-finger
# hands; no training instances. Every other setting is `cpu`'s: choose between 2-finger candidates with
# benchmarks/accuracy.py --dataset data/dataset/cpu-2f-test.
name: cpu-2f-test
out: data/dataset/cpu-2f-test
seed: 0
train_objects: 0
test_objects: 37
scales: [1, 2, 3]
train_hands: [panda-hand, wsg-50, pr2-gripper, robotiq-2f-140]
held_out_hands: [robotiq-2f-85, sawyer-gripper, kinova-2f]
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
