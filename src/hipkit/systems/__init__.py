"""hipkit.systems."""
