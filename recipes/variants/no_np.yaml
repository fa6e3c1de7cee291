# HIP whose PD has no non-periodic branch (Tab. 5 "w/o. NP").
model:
  init_args:
    pd:
      init_args:
        non_periodic: false
