import math

import numpy as np
import pytest
import torch

from hipkit.data.rotations import axis_angle_to_matrix, axis_angle_to_rot6d
from hipkit.data.smplx_kinematics import STAND_IN_REST, SmplxSkeleton
from hipkit.data.smplx_layout import SMPLX_JOINTS, SMPLX_PARENTS

J = {name: i for i, name in enumerate(SMPLX_JOINTS)}


def rotations(frames=1, **axis_angles):
    """(frames, 55, 3, 3) local rotations: identity except the named joints' axis-angles."""
    aa = torch.zeros(frames, 55, 3, dtype=torch.float64)
    for name, value in axis_angles.items():
        aa[:, J[name]] = torch.tensor(value, dtype=torch.float64)
    return axis_angle_to_matrix(aa)


def test_rest_pose_gives_the_rest_joints_and_translation_moves_all():
    skeleton = SmplxSkeleton.stand_in()
    rest = skeleton.positions(rotations())
    torch.testing.assert_close(rest[0], torch.as_tensor(STAND_IN_REST))
    moved = skeleton.positions(rotations(), torch.tensor([[0.5, 0.0, -1.0]], dtype=torch.float64))
    torch.testing.assert_close(moved - rest, torch.tensor([0.5, 0.0, -1.0], dtype=torch.float64).expand(1, 55, 3))


def test_a_shoulder_rotation_moves_its_arm_about_the_shoulder_only():
    skeleton = SmplxSkeleton.stand_in()
    rest = torch.as_tensor(STAND_IN_REST)
    pose = skeleton.positions(rotations(left_shoulder=(0.0, 0.0, math.pi / 2)))[0]
    rz = torch.tensor([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]], dtype=torch.float64)  # 90 deg about z
    shoulder = rest[J["left_shoulder"]]
    for name in ("left_elbow", "left_wrist", "left_index3"):
        torch.testing.assert_close(pose[J[name]], shoulder + rz @ (rest[J[name]] - shoulder))
    untouched = [i for i, name in enumerate(SMPLX_JOINTS) if not name.startswith("left_") or name in
                 ("left_hip", "left_knee", "left_ankle", "left_foot", "left_collar", "left_shoulder", "left_eye")]
    torch.testing.assert_close(pose[untouched], rest[untouched])


def test_rotations_compose_down_the_chain():
    skeleton = SmplxSkeleton.stand_in()
    rest = torch.as_tensor(STAND_IN_REST)
    quarter = (0.0, 0.0, math.pi / 2)
    pose = skeleton.positions(rotations(left_shoulder=quarter, left_elbow=quarter))[0]
    rz = torch.tensor([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]], dtype=torch.float64)
    elbow = rest[J["left_shoulder"]] + rz @ (rest[J["left_elbow"]] - rest[J["left_shoulder"]])
    torch.testing.assert_close(pose[J["left_wrist"]], elbow + rz @ rz @ (rest[J["left_wrist"]] - rest[J["left_elbow"]]))


def test_rot6d_and_axis_angle_inputs_agree():
    torch.manual_seed(0)
    skeleton = SmplxSkeleton.stand_in()
    poses, trans = 0.4 * torch.randn(3, 7, 165, dtype=torch.float64), torch.randn(3, 7, 3, dtype=torch.float64)
    from_aa = skeleton.from_axis_angle(poses, trans)
    assert from_aa.shape == (3, 7, 55, 3)
    torch.testing.assert_close(skeleton.from_rot6d(axis_angle_to_rot6d(poses), trans), from_aa)


def _model_file(path, shape_components, seed=0):
    rng = np.random.default_rng(seed)
    vertices = 60
    tree = np.array([[2**32 - 1, *SMPLX_PARENTS[1:]], list(range(55))], dtype=np.int64)
    regressor = rng.random((55, vertices))
    arrays = {"v_template": rng.normal(size=(vertices, 3)), "shapedirs": rng.normal(size=(vertices, 3, shape_components)),
              "J_regressor": regressor / regressor.sum(1, keepdims=True), "kintree_table": tree,
              "f": np.zeros((1, 3), dtype=np.int64)}
    np.savez(path, **arrays)
    return arrays


def test_model_file_rest_joints_are_regressed_from_the_shaped_template(tmp_path):
    betas = np.random.default_rng(1).normal(size=300)
    model = _model_file(tmp_path / "SMPLX_NEUTRAL_2020.npz", 400)
    skeleton = SmplxSkeleton.from_model(tmp_path / "SMPLX_NEUTRAL_2020.npz", betas)
    shaped = model["v_template"] + np.einsum("vck,k->vc", model["shapedirs"][:, :, :300], betas)
    np.testing.assert_allclose(skeleton.rest.numpy(), model["J_regressor"] @ shaped, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(skeleton.positions(rotations())[0].numpy(), model["J_regressor"] @ shaped,
                               atol=1e-12)
    old = _model_file(tmp_path / "SMPLX_NEUTRAL.npz", 20)  # 10 shape + 10 expression components
    skeleton = SmplxSkeleton.from_model(tmp_path / "SMPLX_NEUTRAL.npz", betas)
    shaped = old["v_template"] + np.einsum("vck,k->vc", old["shapedirs"][:, :, :10], betas[:10])
    np.testing.assert_allclose(skeleton.rest.numpy(), old["J_regressor"] @ shaped, atol=1e-12)


def test_bad_model_files_are_reported(tmp_path):
    arrays = _model_file(tmp_path / "m.npz", 400)
    arrays["kintree_table"] = np.array([[2**32 - 1] + [0] * 54, list(range(55))])
    np.savez(tmp_path / "tree.npz", **arrays)
    with pytest.raises(ValueError, match=r"tree\.npz: kintree_table is not SMPL-X's 55-joint tree"):
        SmplxSkeleton.from_model(tmp_path / "tree.npz")
    np.savez(tmp_path / "partial.npz", v_template=np.zeros((4, 3)))
    with pytest.raises(ValueError, match=r"partial\.npz: not a SMPL-X model file, missing \['J_regressor', "):
        SmplxSkeleton.from_model(tmp_path / "partial.npz")
    (tmp_path / "text.npz").write_text("not a zip")
    with pytest.raises(ValueError, match=r"text\.npz: cannot read as npz .*expected a SMPL-X model \.npz"):
        SmplxSkeleton.from_model(tmp_path / "text.npz")
    with pytest.raises(ValueError, match=r"rotations must be \(\.\.\., 55, 3, 3\)"):
        SmplxSkeleton.stand_in().positions(torch.zeros(2, 54, 3, 3))


def test_the_models_mean_hand_pose_is_added_unless_flat(tmp_path):
    arrays = _model_file(tmp_path / "m.npz", 400)
    mean = np.random.default_rng(2).normal(scale=0.3, size=90)
    np.savez(tmp_path / "hands.npz", **arrays, hands_meanl=mean[:45], hands_meanr=mean[45:])
    skeleton = SmplxSkeleton.from_model(tmp_path / "hands.npz")
    flat = SmplxSkeleton.from_model(tmp_path / "hands.npz", flat_hand_mean=True)
    poses = 0.2 * torch.randn(4, 165, dtype=torch.float64)
    with_mean = poses.clone()
    with_mean[:, 75:] += torch.from_numpy(mean)  # left hand 25-39 (75:120), right hand 40-54 (120:165)
    torch.testing.assert_close(skeleton.from_axis_angle(poses), flat.from_axis_angle(with_mean))
    torch.testing.assert_close(skeleton.from_rot6d(axis_angle_to_rot6d(poses)), skeleton.from_axis_angle(poses))
    assert not torch.allclose(skeleton.from_axis_angle(poses), flat.from_axis_angle(poses))
    assert SmplxSkeleton.from_model(tmp_path / "m.npz").hand_mean is None  # a file without means: none added
