"""``python -m hipkit`` runs the ``hipkit`` command (used by the ablation runner for its subprocesses)."""
from hipkit.cli import main

main()
