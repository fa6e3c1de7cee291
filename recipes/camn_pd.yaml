# CaMN w. P (HIP Tab. 4): recipes/camn.yaml plus HIP's periodicity disentanglement module (PD, frozen, pre-trained
# as a stage) and periodic enhancer on CaMN's fused features h (446-d: the width does not depend on the LSTM sizes).
# The PD block and its stage settings are identical to
# recipes/hip_full.yaml's, so the stage cache (runs/.stages) trains the PD once for both. 40 epochs, as camn.yaml.
seed_everything: 0
trainer:
  max_epochs: 40
  log_every_n_steps: 5
stages:
  fgd: {max_epochs: 15, log_every_n_steps: 5}
  pd: {max_epochs: 30, log_every_n_steps: 5}
model:
  class_path: CaMN
  init_args:
    vocab_size: 512
    face_dim: 51
    hidden: 128
    layers: 2
    text_hidden: 128
    audio_channels: 8   # waveform encoder width (BEAT: 32): its backward dominates the CPU step
    adversarial_from_epoch: null
    optimizer:
      class_path: torch.optim.Adam
      init_args: {lr: 5.0e-4, betas: [0.5, 0.999]}
    discriminator:
      class_path: ConvDiscriminator
    fgd:
      class_path: FGDAutoencoder
    pd:
      class_path: PeriodicityDisentanglement
      init_args: {channels: 10, non_periodic: true, input: velocity}
    enhancer:
      class_path: PeriodicEnhancer
      init_args: {in_dim: 446, channels: 10}   # CaMN's feature width: 142 + 8 + 8 + 128 + 128 + 32
data:
  class_path: BeatDataModule
  init_args:
    root: data/embedded   # the embedded corpus, synthesised when absent; a BEAT v0.2.1 folder works too
    cache_dir: data/cache
    batch_size: 64
