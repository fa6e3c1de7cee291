# HIP without facial information (Tab. 5 "F ×"): no face generator, so the fusion net gets no face features.
model:
  init_args:
    face: null
    fusion:
      init_args:
        face_dim: 0
