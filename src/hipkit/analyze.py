"""``hipkit analyze``: the paper's analysis figures for one motion file (a BVH take or a hipkit gesture ``.npz``).

- Fig. 2 (``periodicity_<joint>_<quantity>_<axis>.png``): the named joint's trajectory along one axis, its
  periodic part from ``bases`` Fourier bases and the non-periodic rest (``hipkit.export.plots``). ``quantity``
  ``"position"`` = world position by forward kinematics (cm, root translation removed, as the ``positions`` batch
  key); ``"rotation"`` = the joint's Euler angle about ``axis`` (degrees).
- Fig. 7 (``phase_manifold.png``), when ``pd_checkpoint`` is given: the per-frame PD phase manifold
  (``PeriodicityDisentanglement.manifold``, one window centred on every frame) in a 2D PCA projection.

Notes:
- A BVH is read with ``every`` / ``offset`` (``every=8`` takes BEAT's 120 fps files to the 15 fps of training).
- In an ``.npz`` the 3 angles of a joint are in the training BVH's channel order, which the file does not record:
  ``axis`` x / y / z then picks the 1st / 2nd / 3rd angle of the triplet. Positions need the file's ``positions``.
- PD weights: a state dict (``weights.pt`` of the stage cache) or a Lightning checkpoint. Channels, window, hidden
  size, kernel and the non-periodic branch are read from the weight shapes; the input kind, fps and amplitude
  rule from ``pd_input`` / ``pd_fps``, else the checkpoint's ``hyper_parameters``, else the PD defaults
  (velocity, 15 fps, deepphase). The take must be at the PD's fps. A ``"rotation"`` PD also needs ``stats``
  (the NormStats ``.npz``) to normalise the poses.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import torch

from hipkit.components.periodicity import PeriodicityDisentanglement
from hipkit.data.bvh import read_bvh
from hipkit.data.kinematics import joint_positions
from hipkit.data.normalization import NormStats
from hipkit.data.skeleton import BEAT141_JOINTS
from hipkit.export.bundle import GestureBundle
from hipkit.export.plots import plot_periodicity, plot_phase_manifold

_AXES = "xyz"


@dataclass
class Take:
    """A motion at ``fps``: joint ``names`` (J,), ``rotations`` (T, J, 3) degrees with their axis letters
    ``orders`` (J,) ("" when unknown), ``positions`` (T, J, 3) cm or None."""

    names: list[str]
    fps: float
    rotations: np.ndarray
    orders: list[str]
    positions: np.ndarray | None

    def joints(self, names: list[str], where: Path) -> np.ndarray:
        missing = [n for n in names if n not in self.names]
        if missing:
            raise ValueError(f"{where}: no joint(s) {missing}; the file has {self.names}")
        return np.array([self.names.index(n) for n in names])


def load_take(path: Path, every: int = 1, offset: int = 0) -> Take:
    """A ``.bvh`` (all joints, positions by FK) or a ``GestureBundle`` ``.npz`` (the 47 BEAT-141 joints)."""
    path = Path(path)
    if path.suffix.lower() == ".npz":
        bundle = GestureBundle.load(path)
        positions = bundle.positions
        if positions is not None and positions.shape[1] != len(BEAT141_JOINTS):
            raise ValueError(f"{path}: positions must hold the {len(BEAT141_JOINTS)} BEAT-141 joints, "
                             f"got {positions.shape[1]}")
        rotations = bundle.pose141.reshape(len(bundle.pose141), -1, 3).astype(np.float64)
        return Take(list(BEAT141_JOINTS), bundle.fps, rotations, [""] * len(BEAT141_JOINTS), positions)
    if path.suffix.lower() != ".bvh":
        raise ValueError(f"{path}: expected a .bvh motion file or a hipkit gesture .npz")
    bvh = read_bvh(path, every=every, offset=offset)
    names = bvh.skeleton.names
    rotations = bvh.motion[:, bvh.skeleton.rotation_columns(names)].reshape(len(bvh.motion), -1, 3)
    orders = [bvh.skeleton.rotation_order(j) for j in range(len(names))]
    return Take(list(names), 1.0 / bvh.frame_time, rotations, orders, joint_positions(bvh))


def joint_trajectory(take: Take, joint: str, axis: str, quantity: str, where: Path) -> np.ndarray:
    """(T,) position (cm) or Euler angle (degrees) of ``joint`` along ``axis``."""
    if axis not in _AXES or quantity not in ("position", "rotation"):
        raise ValueError(f"axis must be x, y or z and quantity position or rotation, got {axis!r}, {quantity!r}")
    j = int(take.joints([joint], where)[0])
    if quantity == "position":
        if take.positions is None:
            raise ValueError(f"{where}: has no joint positions; use quantity='rotation' or save positions")
        return take.positions[:, j, _AXES.index(axis)]
    order = take.orders[j].lower()
    return take.rotations[:, j, order.index(axis) if order else _AXES.index(axis)]


def load_pd(checkpoint: Path, input: str | None = None, fps: float | None = None) -> PeriodicityDisentanglement:
    """A PD in eval mode with the weights of ``checkpoint``: a state dict (stage ``weights.pt``) or a Lightning
    checkpoint. Sizes come from the weight shapes; ``input`` / ``fps`` / ``amplitude`` from the arguments, else the
    checkpoint's ``hyper_parameters``, else the PD defaults (velocity, 15 fps, deepphase)."""
    try:
        state = torch.load(checkpoint, map_location="cpu", weights_only=True)
    except Exception as error:  # torch raises several types for foreign or pickled files
        raise ValueError(f"{checkpoint}: cannot load PD weights with weights_only=True ({error})") from None
    hparams = state.get("hyper_parameters") if isinstance(state, dict) else None
    hparams = hparams if isinstance(hparams, dict) else {}
    if isinstance(state, dict) and isinstance(state.get("state_dict"), dict):
        state = state["state_dict"]
    if not isinstance(state, dict) or "phase_weight" not in state or "encoder.0.weight" not in state:
        raise ValueError(f"{checkpoint}: not a PeriodicityDisentanglement state dict (no phase_weight/encoder)")
    channels, window, _ = state["phase_weight"].shape
    hidden, _, kernel = state["encoder.0.weight"].shape
    layers = sum(1 for k, v in state.items() if re.fullmatch(r"non_periodic\.\d+\.weight", k) and v.ndim == 3)
    pd = PeriodicityDisentanglement(
        channels=channels, non_periodic=layers > 0, window=window, hidden=hidden, kernel=kernel,
        np_layers=max(layers, 1), input=input or hparams.get("input", "velocity"),
        fps=fps or hparams.get("fps", 15.0), amplitude=hparams.get("amplitude", "deepphase"))
    try:
        pd.load_state_dict(state)
    except RuntimeError as error:
        raise ValueError(f"{checkpoint}: weights do not fit a PD of the inferred sizes: {error}") from None
    return pd.eval()


def phase_manifold(take: Take, pd: PeriodicityDisentanglement, stats: Path | None, where: Path) -> np.ndarray:
    """Per-frame PD manifold features (T, 2N) of the take's 47 BEAT-141 joints."""
    idx = take.joints(list(BEAT141_JOINTS), where)
    if pd.input == "velocity":
        if take.positions is None:
            raise ValueError(f"{where}: a velocity PD needs joint positions, the file has none")
        batch = {"positions": torch.as_tensor(take.positions[None][:, :, idx], dtype=torch.float32)}
    else:
        if stats is None:
            raise ValueError("a rotation PD reads normalised poses: give stats (the NormStats .npz)")
        pose = torch.as_tensor(take.rotations[:, idx].reshape(1, len(take.rotations), -1), dtype=torch.float32)
        batch = {"pose": NormStats.load(stats).normalize_pose(pose)}
    with torch.no_grad():
        return pd.manifold(batch)[0].numpy()


def analyze(
    motion: Path,
    out: Path,
    joint: str = "RightHand",
    bases: int = 4,
    axis: Literal["x", "y", "z"] = "y",
    quantity: Literal["position", "rotation"] = "position",
    start: int = 0,
    frames: int | None = None,
    every: int = 1,
    offset: int = 0,
    pd_checkpoint: Path | None = None,
    pd_input: Literal["velocity", "rotation"] | None = None,
    pd_fps: float | None = None,
    stats: Path | None = None,
) -> dict[str, Path]:
    """Write Fig. 2 (and Fig. 7 with ``pd_checkpoint``) for ``motion`` into folder ``out``; returns their paths.

    ``start`` / ``frames``: the frame range analysed (default: the whole take, after ``every`` / ``offset``).
    """
    motion, out = Path(motion), Path(out)
    take = load_take(motion, every, offset)
    stop = len(take.rotations) if frames is None else start + frames
    if not 0 <= start < stop <= len(take.rotations):
        raise ValueError(f"{motion}: frames [{start}, {stop}) are outside the take's {len(take.rotations)} frames")
    take.rotations = take.rotations[start:stop]
    take.positions = None if take.positions is None else take.positions[start:stop]
    signal = joint_trajectory(take, joint, axis, quantity, motion)
    features = None
    if pd_checkpoint is not None:  # everything is checked before the first picture is written
        pd = load_pd(Path(pd_checkpoint), pd_input, pd_fps)
        if abs(pd.fps - take.fps) > 1e-6 * take.fps:
            raise ValueError(f"{motion}: the take is at {take.fps:g} fps but the PD works at {pd.fps:g} fps; read "
                             f"the BVH with every={take.fps / pd.fps:g} (or give pd_fps if the PD's rate is unknown)")
        features = phase_manifold(take, pd, stats, motion)
    unit = "cm" if quantity == "position" else "deg"
    written = {"periodicity": out / f"periodicity_{joint}_{quantity}_{axis}.png"}
    plot_periodicity(signal, take.fps, bases, written["periodicity"], title=f"{motion.name}: {joint} {quantity} "
                     f"{axis} ({unit})")
    if features is not None:
        written["manifold"] = out / "phase_manifold.png"
        plot_phase_manifold(features, None, written["manifold"], title=f"{motion.name}: PD phase manifold (PCA)")
    return written
