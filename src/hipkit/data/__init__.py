"""hipkit.data."""
