# S2G (Ginosar et al. 2019; HIP Tab. 1): audio features -> conv encoder -> 1-D U-Net -> 141, L1 loss.
# The original's adversarial term: set model.init_args.adversarial_from_epoch (e.g. 0) to train with the
# discriminator below. 40 epochs, the gesture-stage budget every row of the tables trains under (hip_full.yaml's).
seed_everything: 0
trainer:
  max_epochs: 40
  log_every_n_steps: 5
stages:
  fgd: {max_epochs: 15, log_every_n_steps: 5}
model:
  class_path: S2G
  init_args:
    audio_dim: 42
    width: 128
    depth: 3
    adversarial_from_epoch: null
    optimizer:
      class_path: torch.optim.Adam
      init_args: {lr: 1.0e-4}
    discriminator:
      class_path: ConvDiscriminator
    fgd:
      class_path: FGDAutoencoder
data:
  class_path: BeatDataModule
  init_args:
    root: data/embedded   # the embedded corpus, synthesised when absent; a BEAT v0.2.1 folder works too
    cache_dir: data/cache
    batch_size: 64
