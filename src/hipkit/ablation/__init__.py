"""hipkit.ablation."""
