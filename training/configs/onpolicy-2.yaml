# The 2-finger network's last stage on its own lists (training/onpolicy.py), as onpolicy-3 for 3 fingers: the
# shipped network (recovered from models/pssn_2f.onnx by `python -m model_export.recover models pssn_2f.onnx
# <out>.pt`) ranks 240 training-split objects at 3 scales with the four catalog 2-finger training hands and one of
# 40 procedural 2-finger grippers each; the oracle checks its first 48 sets; its stage 2 trains 1500 steps on
# them. The held-out robotiq-2f-85, sawyer-gripper and kinova-2f are not among the hands.
name: onpolicy-2
out: runs/onpolicy-2
init: runs/recovered/pssn-2.pt
autoencoder: models/gripper_encoder.onnx
n_fingers: 2
objects: 240
scales: [1, 2, 3]
hands: [panda-hand, wsg-50, pr2-gripper, robotiq-2f-140]
procedural: 40
top: 48
steps: 1500
batch: 8
lr: 2.0e-4
negatives: 256
average_last: 750
