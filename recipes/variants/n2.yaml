# HIP with N = 2 periodic channels in the PD and the enhancer (Tab. 5 "N").
model:
  init_args:
    pd:
      init_args:
        channels: 2
    enhancer:
      init_args:
        channels: 2
