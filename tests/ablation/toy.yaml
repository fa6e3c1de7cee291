# The toy recipe of the ablation tests; needs PYTHONPATH=tests (conftest's folder).
model:
  class_path: ablation.toy.ScoreSystem
data:
  class_path: toy_system.ToyData
trainer:
  max_steps: 2
  accelerator: cpu
  enable_progress_bar: false
  enable_model_summary: false
