"""hipkit.export."""
