# The final test: every catalog hand of `cpu` on 37 test objects that no build before it used (`cpu-3f-test`'s
# 37 evenly spaced ids, which hold `cpu`'s 10 test objects, each moved 3 places along the split: the spacing is
# 6-7 ids, so the two sets are disjoint), at the same 3 scales (111 instances). The 3-finger candidates were
# chosen on `cpu-3f-test` and the 2-finger ones on `cpu`'s test cases, so both lean optimistic there; this build
# only reports the chosen models and the baseline (benchmarks/accuracy.py --dataset data/dataset/cpu-final),
# never chooses between them. No training instances. Every other setting is `cpu`'s.
name: cpu-final
out: data/dataset/cpu-final
seed: 0
train_objects: 0
test_objects: 37
object_phase: 3
scales: [1, 2, 3]
train_hands: [allegro-3f, panda-hand, wsg-50, pr2-gripper, robotiq-2f-140, robotiq-3f, jaco-3f]
held_out_hands: [robotiq-2f-85, sawyer-gripper, kinova-2f, shadow-3f]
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
