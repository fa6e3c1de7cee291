import matplotlib.image
import numpy as np
import pytest
import torch

from hipkit.analyze import analyze, joint_trajectory, load_pd, load_take
from hipkit.components.periodicity import PeriodicityDisentanglement
from hipkit.data.bvh import BvhMotion, write_bvh
from hipkit.data.kinematics import joint_positions
from hipkit.data.skeleton import BEAT141_JOINTS
from hipkit.data.synth.rest_pose import beat_skeleton
from hipkit.export.bundle import GestureBundle
from hipkit.export.bvh_export import rest_motion

T, FPS = 40, 15.0


@pytest.fixture
def take_bvh(tmp_path):
    """BEAT skeleton (ZXY channels) whose right arm swings about X at 1.5 Hz."""
    skeleton = beat_skeleton()
    motion = rest_motion(skeleton, T)
    arm = skeleton.rotation_columns(["RightArm"])  # Z, X, Y columns
    motion[:, arm[1]] = 30.0 * np.sin(2 * np.pi * 1.5 * np.arange(T) / FPS)
    motion[:, arm[0]] = -50.0
    write_bvh(tmp_path / "take.bvh", skeleton, motion, 1 / FPS)
    return tmp_path / "take.bvh", BvhMotion(skeleton, 1 / FPS, motion, 0)


def test_trajectories_from_bvh(take_bvh):
    path, bvh = take_bvh
    take = load_take(path)
    assert take.fps == pytest.approx(FPS)
    hand = joint_positions(bvh, ["RightHand"])[:, 0]
    np.testing.assert_allclose(joint_trajectory(take, "RightHand", "z", "position", path), hand[:, 2], atol=1e-4)
    swing = bvh.motion[:, bvh.skeleton.rotation_columns(["RightArm"])[1]]
    np.testing.assert_allclose(joint_trajectory(take, "RightArm", "x", "rotation", path), swing, atol=1e-5)
    np.testing.assert_allclose(joint_trajectory(take, "RightArm", "z", "rotation", path), -50.0)


def test_trajectories_from_npz(tmp_path):
    rng = np.random.default_rng(0)
    positions, pose = rng.normal(size=(T, 47, 3)), rng.normal(size=(T, 141))
    GestureBundle(pose, FPS, positions=positions).save(tmp_path / "take.npz")
    take = load_take(tmp_path / "take.npz")
    hand = BEAT141_JOINTS.index("LeftHand")
    np.testing.assert_allclose(joint_trajectory(take, "LeftHand", "y", "position", tmp_path), positions[:, hand, 1],
                               rtol=1e-6)
    np.testing.assert_allclose(joint_trajectory(take, "LeftHand", "z", "rotation", tmp_path),
                               pose[:, 3 * hand + 2], rtol=1e-6)
    with pytest.raises(ValueError, match="no joint\\(s\\) \\['Head'\\]"):
        joint_trajectory(take, "Head", "y", "position", tmp_path / "take.npz")


@pytest.mark.parametrize("non_periodic, np_layers", [(True, 3), (False, 2)])
def test_pd_sizes_inferred_from_weights(tmp_path, non_periodic, np_layers):
    torch.manual_seed(0)
    pd = PeriodicityDisentanglement(channels=3, window=9, hidden=8, kernel=5, non_periodic=non_periodic,
                                    np_layers=np_layers).eval()
    torch.save({"state_dict": pd.state_dict()}, tmp_path / "pd.ckpt")
    loaded = load_pd(tmp_path / "pd.ckpt")
    assert (loaded.channels, loaded.window, loaded.input, loaded.fps) == (3, 9, "velocity", 15.0)
    assert (loaded.non_periodic is None) == (not non_periodic)
    x = torch.randn(2, 9, 141)
    for a, b in zip(pd(x), loaded(x)):
        torch.testing.assert_close(a, b)


def test_pd_settings_from_hyper_parameters_unless_given(tmp_path):
    pd = PeriodicityDisentanglement(channels=2, window=7, hidden=4, input="rotation", fps=30.0,
                                    amplitude="paper_literal")
    torch.save({"state_dict": pd.state_dict(), "hyper_parameters": dict(pd.hparams)}, tmp_path / "pd.ckpt")
    loaded = load_pd(tmp_path / "pd.ckpt")
    assert (loaded.input, loaded.fps, loaded.amplitude) == ("rotation", 30.0, "paper_literal")
    loaded = load_pd(tmp_path / "pd.ckpt", input="velocity", fps=15.0)
    assert (loaded.input, loaded.fps) == ("velocity", 15.0)


def test_analyze_writes_both_figures(tmp_path, take_bvh):
    path, _ = take_bvh
    torch.save(PeriodicityDisentanglement(channels=3, window=9, hidden=8).state_dict(), tmp_path / "weights.pt")
    written = analyze(path, tmp_path / "figures", joint="RightHand", bases=3, pd_checkpoint=tmp_path / "weights.pt")
    assert written == {"periodicity": tmp_path / "figures" / "periodicity_RightHand_position_y.png",
                       "manifold": tmp_path / "figures" / "phase_manifold.png"}
    for png in written.values():
        assert matplotlib.image.imread(png).ndim == 3


def test_analyze_errors(tmp_path, take_bvh):
    path, _ = take_bvh
    with pytest.raises(ValueError, match=r"frames \[30, 50\) are outside the take's 40 frames"):
        analyze(path, tmp_path, start=30, frames=20)
    (tmp_path / "take.txt").write_text("")
    with pytest.raises(ValueError, match="expected a .bvh motion file"):
        analyze(tmp_path / "take.txt", tmp_path)
    (tmp_path / "bad.pt").write_bytes(b"junk")
    with pytest.raises(ValueError, match="bad.pt: cannot load PD weights"):
        analyze(path, tmp_path, pd_checkpoint=tmp_path / "bad.pt")
    torch.save(PeriodicityDisentanglement(channels=3, window=9, hidden=8).state_dict(), tmp_path / "weights.pt")
    with pytest.raises(ValueError, match="give stats"):
        analyze(path, tmp_path, pd_checkpoint=tmp_path / "weights.pt", pd_input="rotation")
    with pytest.raises(ValueError, match="the take is at 15 fps but the PD works at 30 fps"):
        analyze(path, tmp_path, pd_checkpoint=tmp_path / "weights.pt", pd_fps=30.0)


def test_rotation_pd_reads_normalised_poses(tmp_path, take_bvh):
    from hipkit.analyze import phase_manifold
    from hipkit.data.normalization import NormStats

    path, bvh = take_bvh
    stats = NormStats(torch.full((141,), 1.0), torch.full((141,), 4.0), torch.zeros(2), torch.ones(2), 0.0, 1.0, "x")
    stats.save(tmp_path / "stats.npz")
    pd = PeriodicityDisentanglement(channels=2, window=7, hidden=4, input="rotation").eval()
    features = phase_manifold(load_take(path), pd, tmp_path / "stats.npz", path)
    pose = bvh.motion[:, bvh.skeleton.rotation_columns(BEAT141_JOINTS)]
    expected = pd.manifold({"pose": torch.as_tensor((pose[None] - 1.0) / 4.0, dtype=torch.float32)})[0]
    torch.testing.assert_close(torch.as_tensor(features), expected)


def test_nothing_is_written_when_an_argument_is_wrong(tmp_path, take_bvh):
    path, _ = take_bvh
    (tmp_path / "bad.pt").write_bytes(b"junk")
    with pytest.raises(ValueError):
        analyze(path, tmp_path / "figures", pd_checkpoint=tmp_path / "bad.pt")
    with pytest.raises(ValueError, match="bases must be in 1..20"):
        analyze(path, tmp_path / "figures", bases=21)
    assert not (tmp_path / "figures").exists()
