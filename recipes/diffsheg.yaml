# DiffSHEG (Chen et al., CVPR 2024): one diffusion denoiser of [pose, face] - an audio layer, an expression
# transformer denoising the face and a gesture transformer denoising the pose that reads the expression's detached
# predicted x0 (one-way face -> body), all on linear attention. Trained on eps (1000 linear-schedule steps); every
# validation/test/generation call samples by DDIM (25 steps) from torch's global RNG, outpainting clips longer than
# the 34-frame window with a 4-frame overlap.
# Official configuration (the release's options, runner.py, train_test_scripts.sh; DiffSHEG's class defaults, ~152.4 M
# parameters on BEAT's 141 + 51 at audio_dim 64, the release's ~155 M holding its HuBERT branch): audio layer width
# 128 (mel-128), audio condition 256, each transformer 8 layers, d_model 512, 8 heads, ff 1024; speaker one-hot 30;
# loss 1000 x MSE(eps) + MSE(velocity of x0) + 100 x Huber(x0); Adam lr 2e-4, gradient norm 0.5, 1000 epochs,
# 34-frame windows at 15 fps; DDIM 25 steps, overlap 4 (outpainted windows from DDIM step 15 of 25 with RePaint
# jumps 3 x 5 and the overlap blended, the release's defaults that its BEAT test keeps), no guidance.
# CPU size here: audio width 32, audio condition 64, 2 layers, d_model 64, 4 heads, ff 128 (~1.0 M parameters);
# the diffusion schedule is the official one (1000 training steps, 25 DDIM steps); 40 epochs, the gesture-stage
# budget every row of the tables trains under (hip_full.yaml's), at the data's batch 64 and 34-frame windows.
# HuBERT branch (the release's, off here: no checkpoint can be bundled): data.init_args.audio_encoder ConcatFeatures
# {encoders: [LibrosaFeatures, Wav2Vec2Features {model_dir: <local hubert-large-ls960-ft>, model_type: hubert}]},
# model.init_args.audio_dim 42 + 1024 and hubert_dim 1024.
# BEAT2: model.init_args.layout: beat2 and face_dim: 100, the data and FGD encoder of recipes/hip_beat2.yaml.
seed_everything: 0
trainer:
  max_epochs: 40
  log_every_n_steps: 5
stages:
  fgd: {max_epochs: 15, log_every_n_steps: 5}
model:
  class_path: DiffSHEG
  init_args:
    audio_dim: 42
    face_dim: 51
    audio_width: 32
    audio_latent: 64
    d_model: 64
    layers: 2
    heads: 4
    ff: 128
    optimizer:
      class_path: torch.optim.Adam
      init_args: {lr: 2.0e-4}
    fgd:
      class_path: FGDAutoencoder
data:
  class_path: BeatDataModule
  init_args:
    root: data/embedded   # the embedded corpus, synthesised when absent; a BEAT v0.2.1 folder works too
    cache_dir: data/cache
    batch_size: 64
