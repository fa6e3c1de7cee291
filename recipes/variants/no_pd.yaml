# HIP without the periodicity disentanglement module (Tab. 5 "P ×"): no PD pseudo-labels, no periodic enhancer.
model:
  init_args:
    pd: null
    enhancer: null
