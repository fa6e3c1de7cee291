"""Euler <-> matrix against hand-computed matrices and round trips; FK against a hand-solved chain and pybvh."""
import itertools

import numpy as np
import pytest

from hipkit.data.bvh import BvhMotion, BvhSkeleton, read_bvh, write_bvh
from hipkit.data.kinematics import (euler_to_matrix, forward_kinematics, joint_positions, local_rotations,
                                    matrix_to_euler)

ORDERS = ["".join(p) for p in itertools.permutations("XYZ")]
RX90 = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]])
RY90 = np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0]])
RZ90 = np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1]])


@pytest.mark.parametrize("angles, order, expected", [
    ([90, 0, 0], "XYZ", RX90),
    ([0, 90, 0], "XYZ", RY90),
    ([0, 0, 90], "XYZ", RZ90),
    ([90, 90, 0], "ZXY", [[0, 0, 1], [1, 0, 0], [0, 1, 0]]),  # Rz(90) @ Rx(90)
    ([90, 0, 90], "XYZ", [[0, -1, 0], [0, 0, -1], [1, 0, 0]]),  # Rx(90) @ Rz(90)
    ([90, 90, 0], "YZX", [[0, 0, 1], [1, 0, 0], [0, 1, 0]]),  # Ry(90) @ Rz(90)
    ([0, 90, 90], "ZYX", [[0, 1, 0], [0, 0, -1], [-1, 0, 0]]),  # Ry(90) @ Rx(90)
])
def test_euler_to_matrix_hand_computed(angles, order, expected):
    np.testing.assert_allclose(euler_to_matrix(np.array(angles, float), order), expected, atol=1e-12)


def test_euler_to_matrix_rotates_vectors_as_listed():
    # ZXY with z = 90, x = 90: the x axis is first turned by Ry(0), Rx(90) (unchanged), then Rz(90) -> +y.
    rotation = euler_to_matrix(np.array([90.0, 90.0, 0.0]), "ZXY")
    np.testing.assert_allclose(rotation @ [1, 0, 0], [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(rotation @ [0, 1, 0], [0, 0, 1], atol=1e-12)


@pytest.mark.parametrize("order", ORDERS)
def test_matrix_to_euler_round_trip(order):
    rng = np.random.default_rng(0)
    angles = np.stack([rng.uniform(-180, 180, 500), rng.uniform(-89.9, 89.9, 500), rng.uniform(-180, 180, 500)], -1)
    matrices = euler_to_matrix(angles, order)
    np.testing.assert_allclose(matrix_to_euler(matrices, order), angles, atol=1e-9)
    locked = angles.copy()
    locked[:, 1] = rng.choice([-90.0, 90.0], 500)  # gimbal lock: angles differ, the rotation must not
    back = matrix_to_euler(euler_to_matrix(locked, order), order)
    np.testing.assert_allclose(euler_to_matrix(back, order), euler_to_matrix(locked, order), atol=1e-9)


def test_bad_rotation_order():
    with pytest.raises(ValueError, match="distinct letters"):
        matrix_to_euler(np.eye(3), "XXY")
    with pytest.raises(ValueError, match="needs 3 angles"):
        euler_to_matrix(np.zeros(2), "XYZ")


def _chain() -> BvhMotion:
    """Root at (1, 2, 3) turned Rz(90); elbow 10 along x, bent Rx(90); hand 5 along y below it."""
    rot = ["Zrotation", "Xrotation", "Yrotation"]
    skeleton = BvhSkeleton(["Root", "Elbow", "Hand"], [-1, 0, 1], [[7, 7, 7], [10, 0, 0], [0, 5, 0]],
                           [["Xposition", "Yposition", "Zposition"] + rot, rot, rot])
    motion = np.array([[1, 2, 3, 90, 0, 0, 0, 90, 0, 0, 0, 0],
                       [1, 2, 3, 0, 0, 0, 0, 0, 0, 0, 0, 0]], dtype=float)
    return BvhMotion(skeleton, 1 / 30, motion, header_lines=0)


def test_two_bone_chain_positions():
    bvh = _chain()
    expected = np.array([[[1, 2, 3], [1, 12, 3], [1, 12, 8]],  # Rz(90)(10,0,0) = (0,10,0); Rz Rx (0,5,0) = (0,0,5)
                         [[1, 2, 3], [11, 2, 3], [11, 7, 3]]])
    np.testing.assert_allclose(joint_positions(bvh, root_translation=True), expected, atol=1e-12)
    np.testing.assert_allclose(joint_positions(bvh), expected - [1, 2, 3], atol=1e-12)
    np.testing.assert_allclose(joint_positions(bvh, ["Hand", "Root"]), (expected - [1, 2, 3])[:, [2, 0]], atol=1e-12)
    rotations = local_rotations(bvh)
    np.testing.assert_allclose(forward_kinematics(bvh.skeleton, rotations, bvh.motion[:, :3]), expected, atol=1e-12)
    np.testing.assert_allclose(forward_kinematics(bvh.skeleton, rotations), expected - [1, 2, 3], atol=1e-12)


def test_local_rotations_follow_each_joints_declared_order():
    bvh = _chain()
    bvh.skeleton.channels[2] = ["Yrotation", "Xrotation", "Zrotation"]
    bvh.motion[0, 9:] = [30, 40, 50]
    rotations = local_rotations(bvh)
    np.testing.assert_allclose(rotations[0, 2], euler_to_matrix(np.array([30.0, 40, 50]), "YXZ"), atol=1e-12)
    np.testing.assert_allclose(rotations[0, 0], RZ90, atol=1e-12)


def test_forward_kinematics_checks_shapes():
    with pytest.raises(ValueError, match=r"\(frames, 3, 3, 3\)"):
        forward_kinematics(_chain().skeleton, np.zeros((2, 2, 3, 3)))


def test_positions_agree_with_pybvh(tmp_path):
    pybvh = pytest.importorskip("pybvh")
    rng = np.random.default_rng(3)
    names = ["Hips", "Spine", "Neck", "Arm", "Hand", "Leg", "Foot"]
    parents = [-1, 0, 1, 2, 3, 0, 5]
    channels = [["Xposition", "Yposition", "Zposition", "Yrotation", "Xrotation", "Zrotation"]]
    channels += [list(np.array(["Xrotation", "Yrotation", "Zrotation"])[rng.permutation(3)]) for _ in names[1:]]
    skeleton = BvhSkeleton(names, parents, rng.normal(0, 10, (7, 3)), channels, {4: rng.normal(size=3)})
    path = tmp_path / "chain.bvh"
    write_bvh(path, skeleton, rng.uniform(-180, 180, (6, skeleton.num_channels)), 1 / 60)
    ours = joint_positions(read_bvh(path), root_translation=True)
    theirs = pybvh.read_bvh_file(path, world_up="+y").joint_positions(centered="world")
    np.testing.assert_allclose(ours, theirs, atol=1e-9)
