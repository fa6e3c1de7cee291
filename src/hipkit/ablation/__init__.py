"""hipkit.ablation: ``hipkit ablate ablations/table5.yaml`` trains every variant of a plan (a base recipe
plus small overrides, ``plan.py``), one ``hipkit fit`` subprocess each (``runner.py``), and tabulates the test
metrics next to the paper's numbers with deltas against a reference row (``table.py``)."""
