# The 4-finger network's last stage on its own lists (training/onpolicy.py), as onpolicy-3 for 3 fingers: the
# shipped network (recovered from models/pssn_4f.onnx by `python -m model_export.recover models pssn_4f.onnx
# <out>.pt`) ranks 240 training-split objects at 3 scales with the allegro hand; the oracle checks its first 48 sets;
# its last stage (grown from the 3-finger network's, the added member unseen) trains on them. No procedural
# grippers: on the many-finger family (procedural_stream 100) none of the network's first 48 sets was valid on
# any of 5 sampled (cloud, gripper) pairs, and a sample with no valid set has nothing to rank. The held-out 5-finger hands are not
# among the hands.
name: onpolicy-4
out: runs/onpolicy-4
init: runs/recovered/pssn-4.pt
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
