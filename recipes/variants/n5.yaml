# HIP with N = 5 periodic channels in the PD and the enhancer (Tab. 5 "N").
model:
  init_args:
    pd:
      init_args:
        channels: 5
    enhancer:
      init_args:
        channels: 5
