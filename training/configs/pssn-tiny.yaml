# Seconds, for the tests: a small K, a few steps.
name: pssn-tiny
out: runs/pssn-tiny
dataset: data/dataset/tiny
autoencoder: null
stage: 1
steps: 4
batch: 2
eval_every: 2
checkpoint_every: 2
model:
  n_fingers: 3
  ks: [32]
