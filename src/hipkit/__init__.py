"""hipkit: reproducible co-speech gesture generation (HIP) as Lightning plugins."""

__version__ = "0.1.0"
