# The shipped model's data: sized (by measuring, see docs/dataset-card.md) to finish in under 60 minutes
# on 2 CPU cores. 3 scales of evenly spaced objects of each side of the split; every train instance gets
# the 7 real training hands and 16 of the 200 procedural grippers (rotating); test instances get the
# real training hands (held-out objects) and the 4 held-out hands (unseen hands).
name: cpu
out: data/dataset/cpu
seed: 0
train_objects: 40
test_objects: 10
scales: [1, 2, 3]
train_hands: [allegro-3f, panda-hand, wsg-50, pr2-gripper, robotiq-2f-140, robotiq-3f, jaco-3f]
held_out_hands: [robotiq-2f-85, sawyer-gripper, kinova-2f, shadow-3f]
procedural_count: 200
procedural_stream: 0
procedural_per_instance: 16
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
