# Tab. 4 of the HIP paper: CaMN with the periodicity disentanglement module P, on BEAT.
# Run: hipkit ablate --plan ablations/table4.yaml  (results in runs/table4/results.md)
title: "Table 4: CaMN with the periodicity disentanglement module P (BEAT)"
metrics:
  - {name: FGD, key: test/FGD, better: lower}
reference: camn
variants:
  - name: camn
    configs: [../recipes/camn.yaml]
    paper: {FGD: 91.3}
  - name: camn_pd
    configs: [../recipes/camn_pd.yaml]
    paper: {FGD: 84.3}
claims:
  - {claim: "P helps CaMN", variant: camn_pd, against: camn, metric: FGD}
