# Tab. 3 of the HIP paper: face animation on BEAT (LAD, FAD of the generated blendshapes).
# Run: hipkit ablate ablations/table3.yaml  (results in runs/table3/results.md)
# TalkSHOW and DiffSHEG sample: scored over 3 seeded samples per test file, as in table1.yaml (whose runs
# these rows reuse when both plans share a runs folder).
title: "Table 3: face animation on BEAT"
metrics:
  - {name: LAD, key: test/LAD, better: lower}
  - {name: FAD, key: test/FAD, better: lower}
reference: habibie
variants:
  - name: habibie
    configs: [../recipes/habibie.yaml]
    paper: {LAD: 0.072, FAD: 0.714}
  - name: talkshow
    configs: [../recipes/talkshow.yaml]
    set: {test_samples: 3}
    paper: {LAD: 0.046, FAD: 0.530}
  - name: diffsheg
    configs: [../recipes/diffsheg.yaml]
    set: {test_samples: 3}
    paper: {LAD: 0.043, FAD: 0.412}
  - name: hip
    configs: [../recipes/hip_full.yaml]
    paper: {LAD: 0.042, FAD: 0.361}
claims:
  - {claim: "HIP's face beats Habibie's (LAD)", variant: hip, against: habibie, metric: LAD}
  - {claim: "HIP's face beats Habibie's (FAD)", variant: hip, against: habibie, metric: FAD}
  - {claim: "HIP's face beats TalkSHOW's (LAD)", variant: hip, against: talkshow, metric: LAD}
  - {claim: "HIP's face beats TalkSHOW's (FAD)", variant: hip, against: talkshow, metric: FAD}
  - {claim: "HIP's face beats DiffSHEG's (LAD)", variant: hip, against: diffsheg, metric: LAD}
  - {claim: "HIP's face beats DiffSHEG's (FAD)", variant: hip, against: diffsheg, metric: FAD}
