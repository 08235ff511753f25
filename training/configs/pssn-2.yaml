# PSSN for 2 contacts on dataset v2 (oracle-checked labels only, `verified_only`), sized for the CPU
# budget (training/ship.sh). Stage 1 trains here for `steps`; each later stage S runs with
# --stage S --init runs/pssn-2/stage<S-1>/last.pt --steps <n> (earlier stages frozen; ship.sh: 1500).
# Learning rates: 1e-3 at every stage (the original's 5e-5 for stages 1 and 2 is for its far longer runs).
name: pssn-2
out: runs/pssn-2
dataset: data/dataset/cpu
autoencoder: runs/autoencoder/last.pt
stage: 1
steps: 3000
batch: 3
lrs: [1.0e-3, 1.0e-3, 1.0e-3, 1.0e-3, 1.0e-3]
eval_every: 200
checkpoint_every: 100
teacher_forcing: true  # later stages train on lists that hold the positives (docs/design-notes.md)
model:
  normals_input: true  # the cloud's normals are an input (docs/design-notes.md)
  set_geometry: true  # later stages see the pairs' geometry and the hand feature
  masks: recall  # only the mask tests that oracle-valid sets pass
  n_fingers: 2
  ks: [256]
