# Tab. 1 of the HIP paper: baselines and HIP on BEAT (4 speakers), official CaMN evaluation.
# The paper's Diversity (10-13.5) is not on the scale of BEAT v1's L1 diversity; compare changes, not values.
# Run: hipkit ablate ablations/table1.yaml  (results in runs/table1/results.md)
# Each baseline is hipkit's compact re-implementation trained on the same data (fidelity notes in each system's
# docstring); the paper does not say whether its baseline numbers were retrained or quoted.
# A2G, TalkSHOW and DiffSHEG sample: each is scored over 3 seeded samples per test file (--test_samples 3:
# mean over the samples; the paired bootstrap draws a file with all its samples).
title: "Table 1: baselines and HIP on BEAT"
metrics:
  - {name: FGD, key: test/FGD, better: lower}
  - {name: SRGR, key: test/SRGR, better: higher}
  - {name: Diversity, key: test/Diversity, better: higher}
  - {name: BeatAlign, key: test/BeatAlign, better: higher}
  - {name: SpeechMotionCorr, key: test/SpeechMotionCorr, better: higher}   # hipkit's measure, not in the paper
reference: camn
variants:
  - name: s2g
    configs: [../recipes/s2g.yaml]
    labels: {Inputs: audio}
    paper: {FGD: 232.6, SRGR: 0.133, Diversity: 10.33, BeatAlign: 0.725}
  - name: trimodal
    configs: [../recipes/trimodal.yaml]
    labels: {Inputs: "audio, text"}
    paper: {FGD: 176.2, SRGR: 0.196, Diversity: 12.17, BeatAlign: 0.766}
  - name: habibie
    configs: [../recipes/habibie.yaml]
    labels: {Inputs: audio}
    paper: {FGD: 183.2, SRGR: 0.208, Diversity: 13.05, BeatAlign: 0.730}
  - name: a2g
    configs: [../recipes/a2g.yaml]
    set: {test_samples: 3}
    labels: {Inputs: audio}
    paper: {FGD: 125.8, SRGR: 0.192, Diversity: 10.52, BeatAlign: 0.767}
  - name: camn
    configs: [../recipes/camn.yaml]
    labels: {Inputs: "audio, text, facial"}
    paper: {FGD: 91.3, SRGR: 0.259, Diversity: 12.86, BeatAlign: 0.779}
  - name: talkshow
    configs: [../recipes/talkshow.yaml]
    set: {test_samples: 3}
    labels: {Inputs: audio}
    paper: {FGD: 106.4, SRGR: 0.271, Diversity: 11.92, BeatAlign: 0.774}
  - name: diffsheg
    configs: [../recipes/diffsheg.yaml]
    set: {test_samples: 3}
    labels: {Inputs: audio}
    paper: {FGD: 85.2, SRGR: 0.275, Diversity: 11.35, BeatAlign: 0.791}
  - name: hip
    configs: [../recipes/hip_full.yaml]
    labels: {Inputs: "audio, text"}
    paper: {FGD: 70.9, SRGR: 0.283, Diversity: 13.51, BeatAlign: 0.787}
claims:
  - {claim: "HIP beats S2G", variant: hip, against: s2g, metric: FGD}
  - {claim: "HIP beats Trimodal", variant: hip, against: trimodal, metric: FGD}
  - {claim: "HIP beats Habibie", variant: hip, against: habibie, metric: FGD}
  - {claim: "HIP beats A2G", variant: hip, against: a2g, metric: FGD}
  - {claim: "HIP beats CaMN", variant: hip, against: camn, metric: FGD}
  - {claim: "HIP beats TalkSHOW", variant: hip, against: talkshow, metric: FGD}
  - {claim: "HIP beats DiffSHEG", variant: hip, against: diffsheg, metric: FGD}
