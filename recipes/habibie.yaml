# Habibie et al. 2021 (HIP Tab. 1 and Tab. 3): audio features -> shared temporal CNN -> face blendshapes and 141 pose,
# L1 losses + an audio-conditioned adversarial term from epoch adversarial_from_epoch (null = reconstruction only).
# 40 epochs, the gesture-stage budget every row of the tables trains under (hip_full.yaml's); the original's
# widths are not known.
seed_everything: 0
trainer:
  max_epochs: 40
  log_every_n_steps: 5
stages:
  fgd: {max_epochs: 15, log_every_n_steps: 5}
model:
  class_path: Habibie
  init_args:
    audio_dim: 42
    face_dim: 51
    width: 128
    layers: 4
    adversarial_from_epoch: 5
    optimizer:
      class_path: torch.optim.Adam
      init_args: {lr: 1.0e-4}
    discriminator:
      class_path: ConvDiscriminator
      init_args: {condition_dim: 42}   # = audio_dim
    fgd:
      class_path: FGDAutoencoder
data:
  class_path: BeatDataModule
  init_args:
    root: data/embedded   # the embedded corpus, synthesised when absent; a BEAT v0.2.1 folder works too
    cache_dir: data/cache
    batch_size: 64
