# The paper's set: 2000 procedural grippers x 10 configurations, 2048-point clouds.
name: autoencoder
out: runs/autoencoder
grippers: 2000
configurations: 10
held_out: 0.1
steps: 20000
batch: 16
lr: 1.0e-3
eval_every: 500
checkpoint_every: 500
