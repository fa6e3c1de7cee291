# BEAT v1's motion autoencoder, the FGD feature extractor, trained on the normalised training windows.
# The official recipe: Adam (0.5, 0.999), lr 2.4e-4, batch 256, 140 epochs; fc_slope 1.0 keeps the LeakyReLU(True)
# quirk of the released ae_300.bin (see README fidelity notes).
seed_everything: 0
trainer:
  max_epochs: 140
model:
  class_path: FGDAutoencoder
  init_args:
    fc_slope: 1.0
data:
  class_path: BeatDataModule
  init_args:
    root: data/embedded
    cache_dir: data/cache
    batch_size: 256
