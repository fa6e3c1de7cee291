# Tab. 2 of the HIP paper: BEAT2 (speaker 2, SMPL-X, 30 fps), scored with EMAGE's evaluation (Beat2Evaluation):
# FGD of EMAGE's skeleton-aware encoder, L1 diversity of joint positions, and BC ("BeatAlign" in the paper).
# The paper prints FGD and BC x10 (PantoMatrix #110), so the scales below put ours on its printing scale.
# Run: hipkit ablate ablations/table2.yaml  (results in runs/table2/results.md)
# Each system is hipkit's re-implementation at a CPU size (fidelity notes in each system's docstring), trained on the
# same data under the same 40-epoch gesture budget; EMAGE and MambaTalk share EMAGE's five part stages (trained once). ProbTalk samples: it is scored over 3 seeded samples per test
# file (--test_samples 3: mean over the samples; the paired bootstrap draws a file with all its samples).
title: "Table 2: HIP and the BEAT2 systems"
metrics:
  - {name: FGD, key: test/FGD, better: lower, scale: 10}
  - {name: Diversity, key: test/Diversity, better: higher}
  - {name: BeatAlign, key: test/BC, better: higher, scale: 10}
reference: hip
variants:
  - name: probtalk
    configs: [../recipes/probtalk.yaml]
    set: {test_samples: 3}
    paper: {FGD: 5.686, Diversity: 11.84, BeatAlign: 7.490}
  - name: emage
    configs: [../recipes/emage.yaml]
    paper: {FGD: 5.512, Diversity: 13.06, BeatAlign: 7.724}
  - name: mambatalk
    configs: [../recipes/mambatalk.yaml]
    paper: {FGD: 5.366, Diversity: 13.05, BeatAlign: 7.812}
  - name: hip
    configs: [../recipes/hip_beat2.yaml]
    paper: {FGD: 5.293, Diversity: 13.11, BeatAlign: 7.948}
claims:
  - {claim: "HIP beats EMAGE (FGD)", variant: hip, against: emage, metric: FGD}
  - {claim: "HIP beats MambaTalk (FGD)", variant: hip, against: mambatalk, metric: FGD}
  - {claim: "HIP beats ProbTalk (FGD)", variant: hip, against: probtalk, metric: FGD}
