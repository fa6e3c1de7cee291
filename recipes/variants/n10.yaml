# HIP with N = 10 periodic channels in the PD and the enhancer (Tab. 5 "N").
model:
  init_args:
    pd:
      init_args:
        channels: 10
    enhancer:
      init_args:
        channels: 10
