# PSSN for 5 contacts (the shadow hand's data, dataset `cpu-many`), on the features of the shipped gripper
# encoder (models/gripper_encoder.onnx: no autoencoder checkpoint is needed, and the service's registered
# hands get the same features), so `unigrasp export --out models --add` joins it to the shipped models.
# Sized for the CPU (training/ship.sh many): every stage starts from the shipped 3-finger network
# (stages 1 to 3; `python -m model_export.recover`, ship.sh passes --init) and trains 400 steps: stage 1 here, each later stage S with
# --stage S --init runs/pssn-5/stage<S-1>/last.pt --steps <n> (earlier stages frozen; ship.sh: 400 each).
# The same settings as pssn-3 otherwise (docs/design-notes.md, "Network").
name: pssn-5
out: runs/pssn-5
dataset: data/dataset/cpu-many
autoencoder: models/gripper_encoder.onnx
stage: 1
steps: 400
batch: 3
lrs: [1.0e-3, 1.0e-3, 1.0e-3, 1.0e-3, 1.0e-3]
eval_every: 200
checkpoint_every: 100
teacher_forcing: true
model:
  normals_input: true
  set_geometry: true
  masks: recall
  # 2 of 5 fingertips may touch 6-10 mm apart: the masks' 1 cm let 89.9 % of the oracle-valid 5-finger sets
  # through, 6 mm 96.4 % (python benchmarks/mask_recall.py --fingers 5 --min-side 0.01 0.006)
  min_side_m: 0.006
  n_fingers: 5
  ks: [256]
