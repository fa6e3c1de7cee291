# EMAGE (Liu et al., CVPR 2024) on BEAT2-format data (layout beat2): five part stages trained alone and frozen
# (face_vq: jaw + FLAME face, upper_vq, hands_vq, lower_vq: legs + translation, global_motion: translation from the
# legs), then the MAGE transformer on their codes (full generation + masked gesture + masked audio gesture modelling;
# latent MSE x 3 + code cross-entropy). Deterministic at test: argmax / nearest codes over 64-frame windows seeded by
# 4 frames. Scored by EMAGE's evaluation (Beat2Evaluation) with EMAGE's FGD encoder, as recipes/hip_beat2.yaml.
# Official configuration (PantoMatrix scripts/EMAGE_2024 configs/emage.yaml, cnn_vqvae_*_30.yaml): VQs hidden =
# code_dim = 256, 256 codes, frame-rate codes (vae_layer 2; lower 4), lr 3e-4, 500-800 epochs; global motion
# VAEConvZero (vae_layer 4); transformer hidden 768, 4 heads, ff 1536, audio_f = motion_f 256, word_dims 300,
# vocabulary 11195, 25 speakers, layers face 4 / word hints 8 / self-encoder 1 / upper, hands, lower 1; 400 epochs,
# batch 64, Adam lr 5e-4 betas (0.5, 0.999), gradient norm 0.99, mask ratio 0.05 -> 1 over the epochs, 64-frame
# windows, 4 seed frames.
# At that size: 128.7 M transformer parameters (audio_dim 42, vocabulary 11195; the release's MAGE_Transformer uses
# 134.5 M, builds 146.3 M with its two unused template layers; the gap is its WavEncoder) + 11.46 M in the stages.
# CPU size here: VQs hidden = code_dim 64, 256 codes, residual_layers 1 (lower 2), global motion hidden 64;
# transformer hidden 128, audio_f = motion_f 64, face 2 / word hints 2 / self 1 / parts 1 layers, motion encoder 1
# residual layer (~2.46 M trainable at vocabulary 512 + 0.50 M in the stages); 40 epochs for each stage and the
# system (the gesture-stage budget of every row), mask ratio over those 40 epochs.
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
  class_path: EMAGE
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
