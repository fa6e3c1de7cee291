import math

import pytest
import torch

from hipkit.data.layout import BEAT, BEAT2
from hipkit.data.rotations import axis_angle_to_rot6d
from hipkit.systems.pose_loss import pose_error


def beat2_pose(axis_angle: torch.Tensor, translation: torch.Tensor) -> torch.Tensor:
    """(..., 165), (..., 3) -> (..., 333) in the beat2 layout."""
    return torch.cat([axis_angle_to_rot6d(axis_angle), translation], dim=-1)


def test_l1_is_the_mean_absolute_error():
    pred, target = torch.randn(2, 5, 141), torch.randn(2, 5, 141)
    assert torch.equal(pose_error(pred, target, BEAT), (pred - target).abs().mean())


def test_geodesic_error_is_the_mean_joint_angle_plus_translation_l1():
    torch.manual_seed(0)
    rest, trans = 0.3 * torch.randn(2, 4, 165, dtype=torch.float64), torch.randn(2, 4, 3, dtype=torch.float64)
    target = beat2_pose(rest, trans)
    turned = rest.clone()
    turned[..., 3 * 18:3 * 19] = 0.0  # left elbow: set to the identity ...
    target_turned = rest.clone()
    target_turned[..., 3 * 18:3 * 19] = torch.tensor([0.0, 0.7, 0.0], dtype=torch.float64)  # ... vs 0.7 rad about y
    pred = beat2_pose(turned, trans + torch.tensor([0.0, 0.3, 0.0], dtype=torch.float64))
    error = pose_error(pred, beat2_pose(target_turned, trans), BEAT2, "geodesic")
    floor = math.acos(1 - 1e-7)  # the clamp's floor for the 54 equal joints
    torch.testing.assert_close(error, torch.tensor((0.7 + 54 * floor) / 55 + 0.3 / 3, dtype=torch.float64))
    assert pose_error(target, target, BEAT2, "geodesic").item() == pytest.approx(floor)


def test_geodesic_error_de_normalises_first():
    torch.manual_seed(1)
    pred, target = (beat2_pose(0.5 * torch.randn(3, 165), torch.randn(3, 3)) for _ in range(2))
    mean, std = torch.randn(333), torch.rand(333) + 0.5
    raw = pose_error(pred, target, BEAT2, "geodesic")
    normalised = pose_error((pred - mean) / std, (target - mean) / std, BEAT2, "geodesic", mean, std)
    torch.testing.assert_close(normalised, raw)


def test_geodesic_needs_a_6d_layout():
    with pytest.raises(ValueError, match="the geodesic pose loss needs a 6D layout; layout 'beat' holds euler"):
        pose_error(torch.zeros(1, 141), torch.zeros(1, 141), BEAT, "geodesic")
    with pytest.raises(ValueError, match="pose loss must be 'l1' or 'geodesic', got 'l2'"):
        pose_error(torch.zeros(1, 141), torch.zeros(1, 141), BEAT, "l2")
