# The 4-finger network's last stage on its own lists (training/onpolicy.py), as onpolicy-3 for 3 fingers:
# the grown network shipped until session 32 (`bash training/ship.sh pssn-many-onpolicy` recovers it from commit
# 04d9a65's models/pssn_4f.onnx) ranks 240 training-split objects at 3 scales with the allegro hand; the oracle
# checks its first 48 sets; its last stage (grown from the 3-finger network's, the added member unseen) trains on
# them. No procedural grippers: on the many-finger family (procedural_stream 100) none of the network's first 48
# sets was valid on any of 5 sampled (cloud, gripper) pairs, and a sample with no valid set has nothing to rank.
# The held-out 5-finger hands are not among the hands. One labelling worker: ship.sh runs N = 4 and 5 side by side.
name: onpolicy-4
out: runs/onpolicy-4
init: runs/recovered/pssn-4-grown.pt
autoencoder: models/gripper_encoder.onnx
n_fingers: 4
objects: 240
scales: [1, 2, 3]
hands: [allegro]
procedural: 0
top: 48
workers: 1
steps: 1500
batch: 8
lr: 2.0e-4
negatives: 256
average_last: 750
