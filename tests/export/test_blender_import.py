"""Blender's own BVH importer opens a hipkit BVH of the full BEAT skeleton and poses it as hipkit's FK does.

Needs a Python with Blender's ``bpy`` module (``pip install bpy==4.2.0`` in a separate Python 3.11 venv; about
350 MB, so not part of the test extra):
``HIPKIT_BLENDER_PYTHON=/path/to/that/python pytest tests/export/test_blender_import.py``. Skipped when unset.
"""
import json
import os
import subprocess

import numpy as np
import pytest

from hipkit.data.bvh import read_bvh
from hipkit.data.kinematics import joint_positions
from hipkit.data.skeleton import JOINTS
from hipkit.data.synth.rest_pose import beat_skeleton
from hipkit.export.bvh_export import write_pose_bvh

BLENDER_PYTHON = os.environ.get("HIPKIT_BLENDER_PYTHON")
PAIRS = [("RightHand", "LeftHand"), ("Head", "RightHandIndex3"), ("Hips", "LeftForeArm")]
IMPORT = """
import json, sys
import bpy
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_anim.bvh(filepath=sys.argv[1], global_scale=1.0, use_fps_scale=False, update_scene_fps=True,
                        update_scene_duration=True, rotate_mode="NATIVE")
arm = next(o for o in bpy.data.objects if o.type == "ARMATURE")
scene = bpy.context.scene
out = {"bones": [b.name for b in arm.data.bones], "frames": [], "fps": scene.render.fps}
start, end = (int(v) for v in arm.animation_data.action.frame_range)
out["range"] = [start, end]
for frame in range(start, end + 1):
    scene.frame_set(frame)
    out["frames"].append({b.name: list(arm.matrix_world @ b.head) for b in arm.pose.bones})
print("RESULT" + json.dumps(out))
"""


@pytest.mark.skipif(not BLENDER_PYTHON, reason="set HIPKIT_BLENDER_PYTHON to a Python with Blender's bpy module")
def test_blender_imports_the_full_skeleton_with_hipkits_joint_distances(tmp_path):
    pose = np.random.default_rng(0).uniform(-40.0, 40.0, (6, 141))
    path = tmp_path / "take.bvh"
    write_pose_bvh(path, pose, beat_skeleton(), fps=15)
    done = subprocess.run([BLENDER_PYTHON, "-c", IMPORT, str(path)], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    result = json.loads(done.stdout.split("RESULT", 1)[1])
    assert set(result["bones"]) == set(JOINTS) and result["range"] == [1, 6] and result["fps"] == 15
    positions = joint_positions(read_bvh(path))  # (6, 75, 3) cm, hipkit's forward kinematics
    for frame, heads in enumerate(result["frames"]):
        for a, b in PAIRS:  # distances do not depend on Blender's axis conversion
            ours = np.linalg.norm(positions[frame, JOINTS.index(a)] - positions[frame, JOINTS.index(b)])
            theirs = np.linalg.norm(np.subtract(heads[a], heads[b]))
            assert theirs == pytest.approx(ours, rel=1e-4), (frame, a, b)
