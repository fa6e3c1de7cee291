import numpy as np
import pytest

from hipkit.data.skeleton import PARENTS
from hipkit.export.render import probe_video, render_video

T, FPS = 20, 15.0


def _positions(frames: int = T) -> np.ndarray:
    """A tiny moving BEAT-sized skeleton: each joint 5 cm above its parent, swaying sideways."""
    depth = np.zeros(len(PARENTS))
    for j, p in enumerate(PARENTS):
        depth[j] = 0 if p < 0 else depth[p] + 1
    sway = np.sin(np.arange(frames) / 3.0)[:, None]
    return np.stack([sway * depth / 10, np.broadcast_to(5.0 * depth, (frames, len(PARENTS))),
                     np.zeros((frames, len(PARENTS)))], axis=-1)


def test_mp4_has_every_frame_and_an_aac_track(tmp_path):
    audio = np.sin(np.arange(int(T / FPS * 16000)) * 0.05).astype(np.float32) * 3.0  # peak > 1 is rescaled
    face = np.random.default_rng(0).uniform(size=(T, 3))
    render_video(tmp_path / "clip.mp4", _positions(), PARENTS, FPS, audio=audio, face=face,
                 face_names=["jawOpen", "browInnerUp", "cheekPuff"])
    info = probe_video(tmp_path / "clip.mp4")
    assert (info.frames, info.video_codec, info.audio_codec) == (T, "h264", "aac")
    assert [p.name for p in tmp_path.iterdir()] == ["clip.mp4"]


def test_without_audio_or_face_and_short_audio_is_padded(tmp_path):
    render_video(tmp_path / "silent.mp4", _positions(), PARENTS, FPS)
    info = probe_video(tmp_path / "silent.mp4")
    assert (info.frames, info.audio_codec) == (T, None)
    render_video(tmp_path / "short.mp4", _positions(), PARENTS, FPS, audio=np.zeros(100))
    info = probe_video(tmp_path / "short.mp4")
    assert (info.frames, info.audio_codec) == (T, "aac")


def test_errors(tmp_path):
    with pytest.raises(ValueError, match=r"positions must be \(T >= 1, J, 3\)"):
        render_video(tmp_path / "x.mp4", np.zeros((T, 75, 2)), PARENTS, FPS)
    with pytest.raises(ValueError, match="parents must give one index"):
        render_video(tmp_path / "x.mp4", _positions(), PARENTS[:-1], FPS)
    with pytest.raises(ValueError, match=r"face must be \(T=20, F\) with F face_names"):
        render_video(tmp_path / "x.mp4", _positions(), PARENTS, FPS, face=np.zeros((T, 2)), face_names=["a"])
    with pytest.raises(ValueError, match="size must be even"):
        render_video(tmp_path / "x.mp4", _positions(), PARENTS, FPS, size=(101, 100))
    (tmp_path / "junk.mp4").write_text("not a video")
    with pytest.raises(ValueError, match="junk.mp4: ffmpeg cannot read it"):
        probe_video(tmp_path / "junk.mp4")
    assert not (tmp_path / "x.mp4").exists()


def test_view_frames_the_upper_body_with_equal_scales():
    from hipkit.export.render import _view_limits

    # root at height 100, head top at 170, hands at 80, feet at 0: feet cut, hands kept.
    points = np.array([[[0.0, 100.0], [0.0, 170.0], [-30.0, 80.0], [30.0, 80.0], [10.0, 0.0]]])
    horizontal, vertical = _view_limits(points, root=0, aspect=2.0)
    assert 0.0 < vertical[0] < 80.0 and vertical[1] > 170.0
    assert vertical[0] == pytest.approx(100 - 0.6 * 70 - 0.05 * 112)
    assert horizontal[0] < -30.0 and horizontal[1] > 30.0
    assert (horizontal[1] - horizontal[0]) == pytest.approx(2.0 * (vertical[1] - vertical[0]))


def test_interrupt_while_rendering_stops_ffmpeg_and_leaves_nothing(tmp_path, monkeypatch):
    """Ctrl-C between two frames: ffmpeg (waiting on its stdin) is killed at once and no file is left; before, the
    render waited on ffmpeg forever (the alarm turns such a hang into a failure)."""
    import signal
    import subprocess

    from hipkit.export import render

    encoders, frames = [], iter(range(10_000))

    class Encoder(subprocess.Popen):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            encoders.append(self)

    def interrupting(self, segments, draw=render.LineCollection.set_segments):
        if next(frames) == 5:
            raise KeyboardInterrupt
        draw(self, segments)

    monkeypatch.setattr(render.subprocess, "Popen", Encoder)
    monkeypatch.setattr(render.LineCollection, "set_segments", interrupting)
    previous = signal.signal(signal.SIGALRM, lambda *_: pytest.fail("render_video hung after the interrupt"))
    signal.alarm(30)
    try:
        with pytest.raises(KeyboardInterrupt):
            render_video(tmp_path / "clip.mp4", _positions(), PARENTS, FPS, audio=np.zeros(30000))
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
    assert len(encoders) == 1 and encoders[0].returncode is not None
    assert list(tmp_path.iterdir()) == []
