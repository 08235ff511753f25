# The shipped gripper autoencoder, sized for the CPU budget (training/ship.sh: about 25 minutes on 2
# cores): 600 procedural grippers x 10 configurations, 2048-point clouds, 1200 steps of 16 clouds.
# The paper's set is 2000 grippers x 10 configurations and 20000 steps (about 4.4 h here at 0.8 s/step):
#   unigrasp train autoencoder --config autoencoder --set grippers=2000 --steps 20000 --out runs/ae-paper
name: autoencoder
out: runs/autoencoder
grippers: 600
configurations: 10
held_out: 0.1
steps: 1200
batch: 16
lr: 1.0e-3
eval_every: 200
checkpoint_every: 200
