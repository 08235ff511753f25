# The 3-finger network's last stage on its own lists (training/onpolicy.py): the shipped network (recovered from
# models/pssn_3f.onnx by `python -m model_export.recover models pssn_3f.onnx <out>.pt`) ranks 240 training-split
# objects at 3 scales with allegro-3f, jaco-3f, robotiq-3f and one of 40 procedural 3-finger grippers each; the
# oracle checks its first 48 sets; its last stage trains 1500 steps on them. About 6 min of labels and 20 of
# training on 2 cores. The held-out shadow-3f is not among the hands.
name: onpolicy-3
out: runs/onpolicy-3
init: runs/recovered/pssn-3.pt
autoencoder: models/gripper_encoder.onnx
n_fingers: 3
objects: 240
scales: [1, 2, 3]
hands: [allegro-3f, jaco-3f, robotiq-3f]
procedural: 40
top: 48
steps: 1500
batch: 8
lr: 2.0e-4
negatives: 256
average_last: 750
