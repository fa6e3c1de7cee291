"""Generation from a trained system: loading a run, per-frame conditions, chunked inference (``hipkit generate``)."""
