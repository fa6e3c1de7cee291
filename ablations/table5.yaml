# Tab. 5 of the HIP paper: ablation on BEAT. F = facial information in the fusion features; P = periodicity
# disentanglement module (w. / w/o. the non-periodic branch NP); N = number of periodic channels.
# Run: hipkit ablate ablations/table5.yaml  (results in runs/table5/results.md)
title: "Table 5: ablation of HIP on BEAT"
base: ../recipes/hip_full.yaml
metrics:
  - {name: FGD, key: test/FGD, better: lower}
reference: no_face_no_pd
variants:
  - name: no_face_no_pd
    configs: [../recipes/variants/no_face.yaml, ../recipes/variants/no_pd.yaml]
    labels: {F: "×", P: "×", N: "×"}
    paper: {FGD: 119.3}
  - name: no_pd
    configs: [../recipes/variants/no_pd.yaml]
    labels: {F: "✓", P: "×", N: "×"}
    paper: {FGD: 97.2}
  - name: no_face
    configs: [../recipes/variants/no_face.yaml, ../recipes/variants/n10.yaml]
    labels: {F: "×", P: "w. NP", N: 10}
    paper: {FGD: 89.4}
  - name: no_np
    configs: [../recipes/variants/no_np.yaml, ../recipes/variants/n10.yaml]
    labels: {F: "✓", P: "w/o. NP", N: 10}
    paper: {FGD: 96.5}
  - name: n2
    configs: [../recipes/variants/n2.yaml]
    labels: {F: "✓", P: "w. NP", N: 2}
    paper: {FGD: 79.7}
  - name: n5
    configs: [../recipes/variants/n5.yaml]
    labels: {F: "✓", P: "w. NP", N: 5}
    paper: {FGD: 72.5}
  - name: full
    configs: [../recipes/variants/n10.yaml]
    labels: {F: "✓", P: "w. NP", N: 10}
    paper: {FGD: 70.9}
claims:
  - {claim: "F helps (with P)", variant: full, against: no_face, metric: FGD}
  - {claim: "F helps (without P)", variant: no_pd, against: no_face_no_pd, metric: FGD}
  - {claim: "P helps (with F)", variant: full, against: no_pd, metric: FGD}
  - {claim: "P helps (without F)", variant: no_face, against: no_face_no_pd, metric: FGD}
  - {claim: "NP matters", variant: full, against: no_np, metric: FGD}
  - {claim: "N = 10 beats N = 5", variant: full, against: n5, metric: FGD}
  - {claim: "N = 5 beats N = 2", variant: n5, against: n2, metric: FGD}
