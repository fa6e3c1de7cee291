# EMAGE's BEAT2 FGD feature extractor (VAESKConv), trained on BEAT2-format 64-frame windows (un-normalised rot6d of
# the 55 SMPL-X joints): geodesic + velocity + acceleration reconstruction on rotation matrices.
# On the embedded corpus in BEAT2's format by default; with EMAGE's released AESKConv_240_100.bin, load it instead:
# EmageFGDAutoencoder(official_weights: /models/AESKConv_240_100.bin). The release's training settings are not
# documented (its yaml does not match the released file): epochs and lr here are hipkit's.
seed_everything: 0
trainer:
  max_epochs: 30
model:
  class_path: EmageFGDAutoencoder
  init_args:
    lr: 3.0e-4
data:
  class_path: Beat2DataModule
  init_args:
    root: data/embedded_beat2
    cache_dir: data/cache
    batch_size: 64
