# Seconds, for the tests: 4 procedural grippers x 3 configurations, a few steps on 512-point clouds.
name: autoencoder-tiny
out: runs/autoencoder-tiny
grippers: 4
configurations: 3
held_out: 0.25
steps: 6
batch: 4
lr: 1.0e-3
eval_every: 3
checkpoint_every: 3
model:
  n_points: 512
