"""hipkit.components."""
