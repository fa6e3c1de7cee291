# Tab. 4 of the HIP paper: CaMN with the periodicity disentanglement module P, on BEAT.
# Run: hipkit ablate ablations/table4.yaml  (results in runs/table4/results.md)
title: "Table 4: CaMN with the periodicity disentanglement module P (BEAT)"
# Both rows train 20 epochs (the other tables' recipes: 40): on 2 CPU cores a CaMN epoch costs about six of HIP's,
# and 20 epochs let 3 seeds of both rows run in one sitting. Raise it (or drop this line) where compute allows.
set: {trainer.max_epochs: 20}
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
