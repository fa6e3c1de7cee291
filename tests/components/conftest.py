"""Component-test fixtures: ``make_batch(b, t, audio_dim, face_dim, vocab, seed)`` builds a ``batches.random_batch``."""
import pytest
from batches import random_batch


@pytest.fixture
def make_batch():
    return random_batch
