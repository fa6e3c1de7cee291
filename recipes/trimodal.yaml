# Trimodal (Yoon et al. 2020; HIP Tab. 1): waveform + text TCN + speaker style VAE + seed poses -> BiGRU -> 141.
# Losses and weights of BEAT's official config: Huber x500, KLD 0.1, diversity 0.01, adversarial 0.5 from epoch 10
# (here from epoch 1 of 2, a guess for a short CPU run; set adversarial_from_epoch: null for reconstruction only).
# CPU sizes: GRU hidden 128 x 2 layers, text TCN width 128, waveform encoder width 8, 2 epochs of 12 steps (a step
# took 6.6-7 s at batch 64 on 2 shared CPU cores without the GAN step: about 5 minutes); for BEAT use the defaults
# (256 x 4, 256, 32).
seed_everything: 0
trainer:
  max_epochs: 2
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
    adversarial_from_epoch: 1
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
