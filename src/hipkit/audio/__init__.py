"""hipkit.audio."""
