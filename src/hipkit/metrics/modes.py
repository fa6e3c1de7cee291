"""The two modes every hipkit metric offers (docs/FIDELITY.md, Metrics).

``"official"`` reproduces the published evaluation code, quirks included; ``"corrected"`` fixes the documented
quirks. Each metric's docstring says what differs.
"""
from __future__ import annotations

MODES = ("official", "corrected")


def check_mode(mode: str) -> None:
    """ValueError naming the choices unless ``mode`` is one of ``MODES``."""
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
