# HIP on BEAT v0.2.1 as the paper trains it (§III-C audio features, §IV implementation details): wav2vec 2.0 content
# (ASR) + speech-emotion features for h^v, windows of 34 frames at 15 fps, batch 256, Adam 5e-4, 200 epochs, N = 10,
# BEAT's vocabulary of 5793 words with fastText vectors, and the FGD autoencoder of BEAT's official recipe.
#   hipkit fit --config recipes/hip_beat.yaml
# Needs what cannot be bundled: BEAT v0.2.1 (speakers 2, 4, 6, 8 of beat_english_v0.2.1/), fastText's
# crawl-300d-2M.vec, and two wav2vec 2.0 models saved with save_pretrained (an ASR one such as
# facebook/wav2vec2-base-960h and a speech-emotion one such as superb/wav2vec2-base-superb-er). Put them at the
# paths below or override them (--data.init_args.root ..., --data.init_args.audio_encoder.init_args.content_dir ...).
# audio_dim = the two models' hidden sizes summed (768 + 768 for base models). The paper does not give the stages'
# epochs: the PD and the face generator train for the paper's 200 epochs with its optimiser, the FGD autoencoder
# for BEAT's 140 (recipes/fgd_autoencoder.yaml).
seed_everything: 0
trainer:
  max_epochs: 200
  log_every_n_steps: 50
  callbacks:
    - class_path: hipkit.export.callback.VideoLoggingCallback
      init_args: {every_n_epochs: 20}
stages:
  fgd: {max_epochs: 140, log_every_n_steps: 50}
  pd: {max_epochs: 200, log_every_n_steps: 50}
  face: {max_epochs: 200, log_every_n_steps: 50}
model:
  class_path: HIP
  init_args:
    optimizer:
      class_path: torch.optim.Adam
      init_args: {lr: 5.0e-4}
    fgd:
      class_path: FGDAutoencoder
    face:
      class_path: FaceGenerator
      init_args:
        audio_dim: 1536
        vocab_size: 5793
        face_dim: 51
        optimizer: {class_path: torch.optim.Adam, init_args: {lr: 5.0e-4}}
    pd:
      class_path: PeriodicityDisentanglement
      init_args:
        channels: 10
        non_periodic: true
        input: velocity
        np_layers: 3   # "multiple convolutional and normalisation layers": two normalisation layers
        optimizer: {class_path: torch.optim.Adam, init_args: {lr: 5.0e-4}}
    enhancer:
      class_path: PeriodicEnhancer
      init_args: {in_dim: 128, channels: 10}
    fusion:
      class_path: FusionNet
      init_args: {audio_dim: 1536, vocab_size: 5793, face_dim: 64, out_dim: 128}  # face_dim = face.hidden
    body:
      class_path: BodyDecoder
      init_args: {in_dim: 128}
    hands:
      class_path: HandDecoder
      init_args: {in_dim: 128}
data:
  class_path: BeatDataModule
  init_args:
    root: /data/beat_english_v0.2.1
    synthesize_if_missing: false
    word_vectors: /data/crawl-300d-2M.vec
    cache_dir: data/cache_beat
    batch_size: 256
    audio_encoder:
      class_path: ContentEmotionFeatures
      init_args:
        content_dir: /models/wav2vec2-base-960h
        emotion_dir: /models/wav2vec2-base-superb-er
