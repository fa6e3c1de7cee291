# MambaTalk (Xu et al. 2024) on BEAT2-format data (layout beat2): EMAGE's five part stages trained alone and frozen
# (face_vq: jaw + FLAME face, upper_vq, hands_vq, lower_vq: legs + translation, global_motion: translation from the
# legs), then MambaTalk's network on their codes: global scan (motion encoder, transformer layers, audio and motion
# Mamba scans) and local scans (word-hint decoder, a 4-layer face Mamba scan, upper / hands / lower attention + Mamba
# each); EMAGE's trainer (full generation + masked gestures with and without words; latent MSE x 3 + code
# cross-entropy). Deterministic at test: argmax / nearest codes over 64-frame windows seeded by 4 frames. Scored by
# EMAGE's evaluation (Beat2Evaluation) with EMAGE's FGD encoder, as recipes/hip_beat2.yaml.
# Official configuration (kkakkkka/MambaTalk configs/mambatalk.yaml, utils/config.py; the VQs: EMAGE's
# cnn_vqvae_*_30.yaml): hidden 768, audio_f 512, motion_f 256, 4 heads, feed forward 768, word-hint decoder 8 layers,
# face scan 4 Mamba layers, part scans 1 each (Mamba d_state 16, d_conv 4, expand 2), 256 codes, word_dims 300,
# vocabulary 11195, 25 speakers; 200 epochs, batch 64, Adam lr 5e-4 betas (0.5, 0.999), gradient norm 0.99, mask
# ratio 0.05 -> 1 over the epochs, 64-frame windows, 4 seed frames.
# At that size: 136.7 M network parameters (audio_dim 42, vocabulary 11195) + 11.46 M in the stages.
# CPU size here: the stages as recipes/emage.yaml; network hidden 128, audio_f = motion_f 64, face scan 2 / word
# hints 2 layers, motion encoder 1 residual layer (2.85 M trainable at vocabulary 512 + 0.50 M in the
# stages); 40 epochs for each stage and the system (the gesture-stage budget of every row), mask ratio over those
# 40 epochs.
seed_everything: 0
trainer:
  max_epochs: 40
  log_every_n_steps: 5
stages:
  fgd: {max_epochs: 30, log_every_n_steps: 5}
  face_vq: {max_epochs: 40, log_every_n_steps: 5}
  upper_vq: {max_epochs: 40, log_every_n_steps: 5}
  hands_vq: {max_epochs: 40, log_every_n_steps: 5}
  lower_vq: {max_epochs: 40, log_every_n_steps: 5}
  global_motion: {max_epochs: 40, log_every_n_steps: 5}
model:
  class_path: MambaTalk
  init_args:
    audio_dim: 42
    vocab_size: 512
    speakers: 30
    hidden: 128
    audio_f: 64
    motion_f: 64
    face_layers: 2
    word_layers: 2
    motion_layers: 1
    mask_epochs: 40
    face_vq:
      class_path: VQVAE1D
      init_args: {layout: beat2, group: jaw, face_dim: 100, hidden: 64, code_dim: 64, codes: 256, downsample: 1, residual_layers: 1, lr: 3.0e-4}
    upper_vq:
      class_path: VQVAE1D
      init_args: {layout: beat2, group: upper, hidden: 64, code_dim: 64, codes: 256, downsample: 1, residual_layers: 1, lr: 3.0e-4}
    hands_vq:
      class_path: VQVAE1D
      init_args: {layout: beat2, group: hands, hidden: 64, code_dim: 64, codes: 256, downsample: 1, residual_layers: 1, lr: 3.0e-4}
    lower_vq:
      class_path: VQVAE1D
      init_args: {layout: beat2, group: [lower, translation], hidden: 64, code_dim: 64, codes: 256, downsample: 1, residual_layers: 2, lr: 3.0e-4}
    global_motion:
      class_path: GlobalMotion
      init_args: {layout: beat2, hidden: 64, residual_layers: 2, lr: 3.0e-4}
    optimizer:
      class_path: torch.optim.Adam
      init_args: {lr: 5.0e-4, betas: [0.5, 0.999]}   # the release's opt_betas
    fgd:
      class_path: EmageFGDAutoencoder
data:
  class_path: Beat2DataModule
  init_args:
    root: data/embedded_beat2
    cache_dir: data/cache
    speakers: [2]   # EMAGE's BEAT2 benchmark speaker
    batch_size: 64
