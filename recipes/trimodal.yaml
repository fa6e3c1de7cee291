# Trimodal (Yoon et al. 2020; HIP Tab. 1): waveform + text TCN + speaker style VAE + seed poses -> BiGRU -> 141.
# Losses and weights of BEAT's official config: Huber x500, KLD 0.1, diversity 0.01, adversarial 0.5 from epoch 10
# (set adversarial_from_epoch: null for reconstruction only).
# CPU sizes: GRU hidden 128 x 2 layers, text TCN width 128, waveform encoder width 8 (BEAT: 256 x 4, 256, 32);
# 40 epochs, the gesture-stage budget every row of the tables trains under (hip_full.yaml's).
seed_everything: 0
trainer:
  max_epochs: 40
  log_every_n_steps: 5
stages:
  fgd: {max_epochs: 15, log_every_n_steps: 5}
model:
  class_path: Trimodal
  init_args:
    vocab_size: 512
    hidden: 128
    layers: 2
    text_hidden: 128
    audio_channels: 8   # waveform encoder width (BEAT: 32): its backward dominates the CPU step
    adversarial_from_epoch: 10
    adversarial_weight: 0.5
    optimizer:
      class_path: torch.optim.Adam
      init_args: {lr: 5.0e-4, betas: [0.5, 0.999]}
    discriminator:
      class_path: ConvDiscriminator
      init_args: {rnn: gru}
    fgd:
      class_path: FGDAutoencoder
data:
  class_path: BeatDataModule
  init_args:
    root: data/embedded   # the embedded corpus, synthesised when absent; a BEAT v0.2.1 folder works too
    cache_dir: data/cache
    batch_size: 64
