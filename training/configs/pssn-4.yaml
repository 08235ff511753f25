# PSSN for 4 contacts on the dataset (v2: the corrected labels). Train stage 1, then each later stage
# with --set stage=S --set init=runs/pssn-4/stage<S-1>/last.pt (earlier stages frozen).
name: pssn-4
out: runs/pssn-4
dataset: data/dataset/cpu
autoencoder: runs/autoencoder/last.pt
stage: 1
steps: 10000
batch: 3
model:
  n_fingers: 4
  ks: [256]
