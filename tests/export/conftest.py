"""Export-test fixtures: a BEAT-layout BVH template (75 joints, 228 channels) with made-up bone offsets."""
import numpy as np
import pytest

from hipkit.data.bvh import BvhSkeleton
from hipkit.data.skeleton import JOINTS, PARENTS

ROTATIONS = ["Xrotation", "Yrotation", "Zrotation"]


def beat_layout_template(seed: int = 0) -> BvhSkeleton:
    """BEAT's hierarchy with random offsets (cm); leaves get End Sites, as in the BEAT files."""
    rng = np.random.default_rng(seed)
    offsets = rng.uniform(-3.0, 3.0, (len(JOINTS), 3)) + np.array([0.0, 5.0, 0.0])
    offsets[0] = [1.5, 95.0, -2.0]
    channels = [["Xposition", "Yposition", "Zposition"] + ROTATIONS] + [list(ROTATIONS) for _ in JOINTS[1:]]
    leaves = set(range(len(JOINTS))) - set(PARENTS)
    return BvhSkeleton(list(JOINTS), list(PARENTS), offsets, channels, {j: np.array([0.0, 2.0, 0.0]) for j in leaves})


@pytest.fixture
def beat_template() -> BvhSkeleton:
    return beat_layout_template()
