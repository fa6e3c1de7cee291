# ProbTalk (Liu et al., CVPR 2024) on BEAT2-format data: a holistic PQ-VAE over [pose, face] (stage pq_vae;
# trained alone, frozen), a MaskGIT-style bidirectional transformer predicting its codes from audio, speaker and
# motion context (masked-token cross-entropy, cosine mask schedule), and a transformer refiner of the decoded
# motion trained on the PQ-VAE's noisy reconstructions. Every validation/test/generation call samples (8 decoding
# iterations, Gumbel re-masking) from torch's global RNG, in windows seeded by the previous window's last frames.
# Official configuration (the release's config/vq.json, config/transformer.json, nets/inpainting/*.py): PQ-VAE
# hidden 1024, 2 residual layers, x8 down-sampling, 4 groups x 128 codes x 128 channels (latent 512), EMA decay
# 0.99, beta 0.25; predictor: wav2vec audio -> 256, motion-context encoder 512, transformer width 512, 6 layers,
# 8 heads, speaker embedding; MaskGIT T 8, choice temperature 4.5; refiner width 512, 6 layers, 8 heads, input
# noise 0.05, 30-frame motion context in half the clips; 100 epochs each step, batch 128, AdamW (0.9, 0.99)
# lr 1e-4, gradient norm 5; 180-frame test slices with 30 frames of overlap (here 176 / 32: whole codes).
# ProbTalk's defaults with those sizes on BEAT2 (333 + 100 channels, audio_dim 42) hold 58.66 M trainable
# parameters (predictor 26.03 M, refiner 26.45 M, audio encoder 1.22 M, context encoder 4.95 M) + 39.64 M in the
# PQ-VAE.
# CPU size here: PQ-VAE hidden 128, 4 groups x 128 codes x 16 channels; transformer and refiner width 64, 2 layers,
# 4 heads; encoders 64 (0.56 M trainable + 0.66 M in the PQ-VAE); 40 epochs for the PQ-VAE and the system (the
# gesture-stage budget of the tables), batch 64 of the data's 64-frame windows; sampling windows 64, overlap 16, and
# training contexts of 16 frames (= overlap).
# Data and FGD encoder as recipes/hip_beat2.yaml.
seed_everything: 0
trainer:
  max_epochs: 40
  log_every_n_steps: 5
stages:
  fgd: {max_epochs: 30, log_every_n_steps: 5}
  pq_vae: {max_epochs: 40, log_every_n_steps: 5}
model:
  class_path: ProbTalk
  init_args:
    audio_dim: 42
    face_dim: 100
    audio_hidden: 64
    context_hidden: 64
    width: 64
    layers: 2
    heads: 4
    refiner_width: 64
    refiner_layers: 2
    window: 64
    overlap: 16
    context_frames: 16   # = overlap, as the release's 30 / 30: training contexts as long as sampling's seeds
    pq_vae:
      class_path: PQVAE1D
      init_args: {layout: beat2, hidden: 128, code_dim: 64, codes: 128, groups: 4, downsample: 8, face_dim: 100}
    optimizer:
      class_path: torch.optim.AdamW
      init_args: {lr: 1.0e-4, betas: [0.9, 0.99]}
    fgd:
      class_path: EmageFGDAutoencoder
data:
  class_path: Beat2DataModule
  init_args:
    root: data/embedded_beat2
    cache_dir: data/cache
    speakers: [2]   # EMAGE's BEAT2 benchmark speaker
    batch_size: 64
