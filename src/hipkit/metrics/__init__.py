"""hipkit.metrics."""
