# HIP, the full model (Table 5's last row): face features (F), PD with the non-periodic branch (P w. NP), N = 10.
# hipkit fit --config recipes/hip_full.yaml trains the stages (FGD autoencoder, PD, face generator; cached in
# runs/.stages), then the gesture stage, then tests and prints FGD, SRGR, Diversity, BeatAlign, LAD, FAD.
# Sizes and epochs are set so that the whole job fits in 15 minutes on 2 CPU cores on the embedded corpus;
# the paper trains 200 epochs at batch 256 with wav2vec 2.0 features: recipes/hip_beat.yaml is that recipe for BEAT.
seed_everything: 0
trainer:
  max_epochs: 40
  log_every_n_steps: 5
  callbacks:  # a rendered validation clip (MP4 with audio), Fig. 2 and Fig. 7 pictures, logged to wandb
    - class_path: hipkit.export.callback.VideoLoggingCallback
      init_args: {every_n_epochs: 20}
stages:
  fgd: {max_epochs: 15, log_every_n_steps: 5}
  pd: {max_epochs: 30, log_every_n_steps: 5}
  face: {max_epochs: 30, log_every_n_steps: 5}
model:
  class_path: HIP
  init_args:
    optimizer:
      class_path: torch.optim.Adam
      init_args: {lr: 5.0e-4}   # the paper's learning rate
    fgd:
      class_path: FGDAutoencoder
    face:
      class_path: FaceGenerator
      init_args: {audio_dim: 42, vocab_size: 512, face_dim: 51}
    pd:
      class_path: PeriodicityDisentanglement
      init_args: {channels: 10, non_periodic: true, input: velocity}
    enhancer:
      class_path: PeriodicEnhancer
      init_args: {in_dim: 128, channels: 10}
    fusion:
      class_path: FusionNet
      init_args: {audio_dim: 42, vocab_size: 512, face_dim: 64, out_dim: 128}  # face_dim = face.hidden
    body:
      class_path: BodyDecoder
      init_args: {in_dim: 128}
    hands:
      class_path: HandDecoder
      init_args: {in_dim: 128}
data:
  class_path: BeatDataModule
  init_args:
    root: data/embedded   # the embedded corpus, synthesised when absent; a BEAT v0.2.1 folder works too
    cache_dir: data/cache
    batch_size: 64
