# The paper's scale, for a cluster (`--address`): every object of the split x 5 scales; every train
# instance gets all real training hands and all 200 procedural grippers; test instances get the real
# training hands and the 4 held-out hands. Not run on a laptop.
name: full
out: data/dataset/full
seed: 0
train_objects: null
test_objects: null
scales: [0, 1, 2, 3, 4]
train_hands: [allegro-3f, panda-hand, wsg-50, pr2-gripper, robotiq-2f-140, robotiq-3f, jaco-3f]
held_out_hands: [robotiq-2f-85, sawyer-gripper, kinova-2f, shadow-3f]
procedural_count: 200
procedural_stream: 0
procedural_per_instance: null
test_with_train_hands: true
max_pairs: 100000
max_triplets: 50000
checks_per_pair: 256
valid_cap: 256
audit_per_pair: 32
proposals_per_pair: 1024
proposal_check_share: 0.5
hands_per_unit: 8
range_samples: 4000
oracle_batch: 256
