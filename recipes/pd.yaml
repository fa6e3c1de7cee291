# Periodicity disentanglement (PD, HIP section III-B) pre-learned alone on the motion windows.
# hipkit fit --config recipes/pd.yaml   (hip_full.yaml trains the same stage itself)
seed_everything: 0
trainer:
  max_epochs: 30
model:
  class_path: PeriodicityDisentanglement
  init_args:
    channels: 10          # N, the number of phase channels (Table 5 varies 2 / 5 / 10)
    non_periodic: true    # the NP branch (Table 5 "w/o NP" sets false)
    input: velocity       # world-space joint velocity, as the paper says; or "rotation"
data:
  class_path: BeatDataModule
  init_args:
    root: data/embedded   # the embedded corpus (synthesised when absent); point at a BEAT folder to use BEAT
    cache_dir: data/cache
    batch_size: 128
