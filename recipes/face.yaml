# Face animation generator (HIP section III-C): audio + transcript + speaker + emotion -> ARKit blendshapes.
seed_everything: 0
trainer:
  max_epochs: 30
model:
  class_path: FaceGenerator
  init_args:
    audio_dim: 42         # LibrosaFeatures' width (13 MFCC + deltas + pitch, energy, onset)
    vocab_size: 512       # >= the corpus vocabulary (365 words in the embedded corpus; 5793 on BEAT's 4 speakers)
    face_dim: 51
data:
  class_path: BeatDataModule
  init_args:
    root: data/embedded
    cache_dir: data/cache
    batch_size: 128
