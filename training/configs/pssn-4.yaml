# PSSN for 4 contacts (the allegro hand's data, dataset `cpu-many`), on the features of the shipped gripper
# encoder (models/gripper_encoder.onnx: no autoencoder checkpoint is needed, and the service's registered
# hands get the same features), so `unigrasp export --out models --add` joins it to the shipped models.
# Sized for the CPU (training/ship.sh many): every stage starts from the shipped 3-finger network
# (stages 1 to 3; `python -m model_export.recover`, ship.sh passes --init) and trains 400 steps: stage 1 here, each later stage S with
# --stage S --init runs/pssn-4/stage<S-1>/last.pt --steps <n> (earlier stages frozen; ship.sh: 400 each).
# The same settings as pssn-3 otherwise (docs/design-notes.md, "Network").
name: pssn-4
out: runs/pssn-4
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
  n_fingers: 4
  ks: [256]
