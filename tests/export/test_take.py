import numpy as np

from hipkit.data.annotations import read_face_json
from hipkit.data.bvh import read_bvh
from hipkit.data.kinematics import joint_positions
from hipkit.data.skeleton import BEAT141_CHANNELS
from hipkit.export.bundle import GestureBundle
from hipkit.export.render import probe_video
from hipkit.export.take import export_take


def test_export_take_writes_consistent_files(tmp_path, beat_template):
    rng = np.random.default_rng(0)
    pose, face = rng.uniform(-60, 60, (12, 141)), rng.uniform(0, 1, (12, 2))
    written = export_take(tmp_path / "out", "take", pose, 15.0, beat_template, face=face,
                          face_names=["jawOpen", "eyeBlinkLeft"], audio=rng.normal(0, 0.1, 12800),
                          metadata={"speaker": 2}, video=True)
    assert set(written) == {"bvh", "npz", "face", "video"}
    bvh = read_bvh(written["bvh"])
    np.testing.assert_allclose(bvh.motion[:, BEAT141_CHANNELS], pose, atol=1e-6)
    bundle = GestureBundle.load(written["npz"])
    np.testing.assert_allclose(bundle.positions, joint_positions(bvh), atol=1e-3)
    assert bundle.metadata["speaker"] == 2 and len(bundle.metadata["joints"]) == 75
    assert bundle.audio.shape == (12800,)
    assert read_face_json(written["face"]).weights.shape == (45, 2)  # 4 * (12 - 1) + 1 frames at 60 fps
    info = probe_video(written["video"])
    assert (info.frames, info.audio_codec) == (12, "aac")
