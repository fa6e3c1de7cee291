"""SMPL-X mesh vertices from BEAT2 poses by linear blend skinning, for BEAT2's face vertex metrics.

``SmplxMesh.load(path)`` reads the user's SMPL-X model ``.npz`` (``SMPLX_NEUTRAL_2020.npz`` and the other genders;
licence-gated, never bundled or downloaded): what ``SmplxModel.load`` reads and checks (``v_template``,
``shapedirs``, ``J_regressor``, ``kintree_table``, ``hands_meanl`` / ``hands_meanr``), plus the pose blend shapes
``posedirs`` (V, 3, 486), the skinning ``weights`` (V, 55) and the faces ``f`` (F, 3).

``vertices(poses, betas, expressions, translation)`` computes, per frame, in float64 on the CPU:

1. ``v_shaped = v_template + S betas + E psi``: S the first min(B, 300) shape directions (10 for files whose
   ``shapedirs`` has fewer than 400 columns), E the first min(E, 100) expression directions (``shapedirs`` columns
   300.., or 10.. for those files).
2. ``J = J_regressor v_shaped`` (55, 3): the rest joints, regressed with the expression.
3. ``R_j``: Rodrigues of the 55 axis-angles; the model's mean hand pose is added to the fingers' (columns 75:165)
   unless ``flat_hand_mean``.
4. ``v_posed = v_shaped + P f``, the pose feature ``f`` (486,) being ``R_j - I`` of joints 1..54, each row-major,
   and ``P`` (V * 3, 486) the file's ``posedirs`` (V, 3, 486) in C order.
5. Down SMPL-X's tree: ``G_0 = R_0, p_0 = J_0; G_j = G_parent R_j, p_j = p_parent + G_parent (J_j - J_parent)``
   (``smplx_kinematics.down_the_tree``, with each frame's rest joints), then
   ``v = sum_j w_vj (G_j (v_posed - J_j) + p_j) + t``.

This is the ``smplx`` package's SMPL-X forward (``smplx.lbs.lbs`` plus ``transl``) of a model built with
``use_pca=False``, the same ``flat_hand_mean`` (default False, as EMAGE), ``num_betas = B`` and
``num_expression_coeffs = E``, called with ``global_orient = poses[:, 0:3]``, ``body_pose = 3:66``,
``jaw_pose = 66:69``, ``leye_pose = 69:72``, ``reye_pose = 72:75``, ``left_hand_pose = 75:120``,
``right_hand_pose = 120:165``, ``betas``, ``expression`` and ``transl``. Deviations:

- float64 throughout, from the file's values; smplx computes in float32 unless told otherwise and casts the file's
  arrays to float32 even when told ``dtype=torch.float64``.
- Rodrigues is exact; smplx's ``batch_rodrigues`` takes the angle as ``|r + 1e-8|`` (rotations off by ~1e-8 rad).
- Longer ``betas`` / ``expressions`` than the file holds are cut to its components (smplx caps ``num_betas`` /
  ``num_expression_coeffs`` the same way), except that for a file with fewer than 400 ``shapedirs`` columns smplx
  with ``num_betas`` > 10 takes up to that many columns as shape, its expression directions included; hipkit
  takes 10, as ``SmplxModel``.

Checked once against smplx 0.1.28 (not a dependency) on a synthetic full-size model (10,475 vertices, both
``shapedirs`` sizes, hand mean on and off): with the file's arrays in float32, float64 and exact Rodrigues, the
vertices agree to 1e-15; with smplx's Rodrigues, to 2e-8.

``face_vertices(jaw, expressions, betas)``: the mesh of EMAGE's face metrics (docs/EMAGE_EVALUATION.md 5): all
joints at zero but the jaw (joint 22), the hand mean applied, no translation.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from hipkit.data.npz import open_npz
from hipkit.data.rotations import axis_angle_to_matrix
from hipkit.data.smplx_kinematics import HAND_POSE_DIM, SmplxModel, down_the_tree, tree_offsets
from hipkit.data.smplx_layout import NUM_SMPLX_JOINTS, POSE_DIM

POSE_FEATURES = 9 * (NUM_SMPLX_JOINTS - 1)  # 486: R_j - I of joints 1..54
_JAW = slice(66, 69)  # joint 22's axis-angle in the 165 poses
_CHUNK_VERTICES = 1 << 20  # frames x vertices skinned at once (about 100 frames of the real mesh, ~100 MB)


@dataclass(frozen=True, eq=False)
class SmplxMesh:
    """A SMPL-X model's mesh: ``model`` (rest shape and joints), ``posedirs`` (V, 3, 486), ``weights`` (V, 55),
    ``faces`` (F, 3)."""

    model: SmplxModel
    posedirs: np.ndarray
    weights: np.ndarray
    faces: np.ndarray

    @classmethod
    def load(cls, path: Path | str, flat_hand_mean: bool = False) -> SmplxMesh:
        """Read and check a SMPL-X model ``.npz``; ``flat_hand_mean`` drops its mean hand pose."""
        model, path = SmplxModel.load(path, flat_hand_mean), Path(path)
        with open_npz(path, "a SMPL-X model .npz") as npz:
            missing = sorted({"posedirs", "weights", "f"} - set(npz.files))
            if missing:
                raise ValueError(f"{path}: a SMPL-X model file without its mesh, missing {missing}")
            posedirs, weights, faces = npz["posedirs"], npz["weights"], npz["f"]
        vertices = len(model.template)
        for key, array, shape in (("posedirs", posedirs, (vertices, 3, POSE_FEATURES)),
                                  ("weights", weights, (vertices, NUM_SMPLX_JOINTS)), ("f", faces, (len(faces), 3))):
            if array.shape != shape:
                expected = "(F, 3)" if key == "f" else str(shape)
                raise ValueError(f"{path}: {key} must be {expected} for its {vertices} vertices, got {array.shape}")
        return cls(model, posedirs.astype(np.float64), weights.astype(np.float64), faces.astype(np.int64))

    def vertices(self, poses: torch.Tensor, betas: torch.Tensor | None = None,
                 expressions: torch.Tensor | None = None, translation: torch.Tensor | None = None) -> torch.Tensor:
        """Axis-angle ``poses`` (T, 165), ``betas`` (B,), ``expressions`` (T, E), ``translation`` (T, 3)
        -> vertices (T, V, 3) float64."""
        model = self.model
        poses = _frames(poses, "poses", POSE_DIM)
        frames = len(poses)
        shaped = torch.from_numpy(model.template)  # (V, 3)
        if betas is not None:
            betas = torch.as_tensor(betas, dtype=torch.float64, device="cpu")
            if betas.ndim != 1:
                raise ValueError(f"betas must be (B,), got {tuple(betas.shape)}")
            k = min(len(betas), model.shapedirs.shape[2])
            shaped = shaped + torch.from_numpy(model.shapedirs[:, :, :k]) @ betas[:k]
        if expressions is None:
            expressions = poses.new_zeros(frames, 0)
        expressions = _frames(expressions, "expressions", None, frames)
        e = min(expressions.shape[1], model.expression_dirs.shape[2])
        expressions, expression_dirs = expressions[:, :e], torch.from_numpy(model.expression_dirs[:, :, :e])
        if model.hand_mean is not None:
            hands = poses[:, -HAND_POSE_DIM:] + torch.from_numpy(model.hand_mean)
            poses = torch.cat([poses[:, :-HAND_POSE_DIM], hands], 1)
        out = poses.new_empty(frames, len(shaped), 3)
        step = max(1, _CHUNK_VERTICES // len(shaped))
        for start in range(0, frames, step):
            part = slice(start, start + step)
            expression = torch.einsum("vck,nk->nvc", expression_dirs, expressions[part])
            out[part] = self._skin(poses[part], shaped + expression)
        if translation is not None:
            out += _frames(translation, "translation", 3, frames)[:, None]
        return out

    def face_vertices(self, jaw: torch.Tensor, expressions: torch.Tensor,
                      betas: torch.Tensor | None = None) -> torch.Tensor:
        """EMAGE's face-metric mesh: jaw axis-angle (T, 3), ``expressions`` (T, E), ``betas`` (B,) -> (T, V, 3)."""
        jaw = _frames(jaw, "jaw", 3)
        poses = jaw.new_zeros(len(jaw), POSE_DIM)
        poses[:, _JAW] = jaw
        return self.vertices(poses, betas, expressions)

    def _skin(self, poses: torch.Tensor, shaped: torch.Tensor) -> torch.Tensor:
        """Axis-angle (n, 165) with the hand mean, shaped rest vertices (n, V, 3) -> posed vertices (n, V, 3)."""
        n, vertices = shaped.shape[:2]
        rest = torch.einsum("jv,nvc->njc", torch.from_numpy(self.model.regressor), shaped)  # (n, 55, 3)
        rotations = axis_angle_to_matrix(poses.reshape(n, NUM_SMPLX_JOINTS, 3))  # (n, 55, 3, 3)
        feature = (rotations[:, 1:] - torch.eye(3, dtype=torch.float64)).reshape(n, POSE_FEATURES)
        posedirs = torch.from_numpy(self.posedirs).reshape(-1, POSE_FEATURES).T  # (486, V * 3), as smplx holds it
        posed = shaped + (feature @ posedirs).reshape(n, vertices, 3)
        glob, pos = down_the_tree(rotations, tree_offsets(rest))
        shift = pos - (glob @ rest[..., None])[..., 0]  # (n, 55, 3): p_j - G_j J_j
        blended = torch.einsum("vj,njk->nvk", torch.from_numpy(self.weights),
                               torch.cat([glob.reshape(n, NUM_SMPLX_JOINTS, 9), shift], -1))  # (n, V, 12)
        linear = blended[..., :9].reshape(n, vertices, 3, 3)
        return (linear * posed[:, :, None, :]).sum(-1) + blended[..., 9:]


def _frames(values: torch.Tensor, name: str, width: int | None, frames: int | None = None) -> torch.Tensor:
    """``values`` as a float64 CPU tensor (T, width), checked (T = ``frames`` and ``width`` where given)."""
    values = torch.as_tensor(values, dtype=torch.float64, device="cpu")
    if values.ndim != 2 or (width is not None and values.shape[1] != width) \
            or (frames is not None and len(values) != frames):
        expected = f"({'T' if frames is None else frames}, {'E' if width is None else width})"
        raise ValueError(f"{name} must be {expected}, got {tuple(values.shape)}")
    return values
