# CaMN (BEAT's Cascaded Motion Network; HIP Tab. 1 and Tab. 4 "CAMN"), the released-config behaviour: the Huber
# reconstruction loss only (BEAT's no_adv_epoch 200 > its 100 epochs). For the author-stated recipe (PantoMatrix #14)
# set model.init_args.adversarial_from_epoch: 40 (with 100 epochs) and keep the discriminator below.
# hipkit fit --config recipes/camn.yaml trains the FGD stage (shared with every recipe), then CaMN, then tests.
# CPU sizes: BiLSTMs hidden 128 x 2 layers, text TCN width 128, waveform encoder width 8 (BEAT: 256 x 4, 256, 32);
# 40 epochs, the gesture-stage budget every row of the tables trains under (hip_full.yaml's). For BEAT use the class
# defaults, vocab_size 5793, batch_size 256 and 100 epochs.
seed_everything: 0
trainer:
  max_epochs: 40
  log_every_n_steps: 5
stages:
  fgd: {max_epochs: 15, log_every_n_steps: 5}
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
      init_args: {lr: 5.0e-4, betas: [0.5, 0.999]}   # BEAT's lr at batch 256 (2.5e-4 x 256 / 128), kept at 64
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
