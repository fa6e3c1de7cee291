"""MP4 preview of a generated take: skeleton front view + main blendshape curves, with the speech audio.

``render_video(path, positions (T, J, 3), parents (J,), fps, audio (S,) | None, face (T, F) | None, face_names)``
draws every frame with matplotlib (Agg; one figure, static parts drawn once, moving artists blitted onto it) and
pipes the RGBA frames to the ffmpeg binary of the ``imageio-ffmpeg`` wheel: H.264 (yuv420p) video at ``fps``, AAC
audio. ``probe_video(path)`` reads a file's frame count and streams back with the same binary.

View: world axes ``axes = (horizontal, vertical)``, default (0, 1) = X right, Y up: the front view of a Y-up BVH
character facing +Z (BEAT). The camera is fixed over the clip and frames the upper body: from the top of the
skeleton down to 0.6 x (top - root height) below the root's lowest point (or the lowest joint, if higher), so
hands hanging at the hips stay in view and the legs are cut at the thighs. All bones are drawn, fingers included.
Audio is trimmed or zero-padded to the video's T / fps seconds; a waveform whose peak exceeds 1 is scaled to peak 1.
ffmpeg runs in a session of its own, so a Ctrl-C reaches Python alone, which kills ffmpeg and deletes the temp file
(as on any error while drawing).
"""
from __future__ import annotations

import os
import re
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import imageio_ffmpeg
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure

from hipkit.atomic import atomic_path

MAIN_BLENDSHAPES = ("jawOpen", "mouthSmileLeft", "browInnerUp", "eyeBlinkLeft")


@dataclass
class VideoInfo:
    """What ffmpeg reports about a media file: decoded video ``frames`` and codec names (None when absent)."""

    frames: int
    video_codec: str | None
    audio_codec: str | None


def probe_video(path: str | os.PathLike) -> VideoInfo:
    """Count the video frames of ``path`` (stream copy to the null muxer) and read its stream codecs."""
    result = subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-hide_banner", "-nostdin", "-i", str(path),
                             "-map", "0:v:0?", "-c", "copy", "-f", "null", "-"], capture_output=True, text=True)
    if result.returncode != 0:
        raise ValueError(f"{path}: ffmpeg cannot read it: {result.stderr.strip()[-500:]}")
    frames = re.findall(r"frame=\s*(\d+)", result.stderr)
    codec = {kind: re.search(rf"Stream #0:\d+.*?: {kind}: (\w+)", result.stderr) for kind in ("Video", "Audio")}
    return VideoInfo(int(frames[-1]) if frames else 0, *(m.group(1) if m else None for m in codec.values()))


def _view_limits(points: np.ndarray, root: int, aspect: float) -> tuple[tuple[float, float], tuple[float, float]]:
    """(T, J, 2) projected points -> (horizontal, vertical) limits framing the upper body with a 5 % margin,
    widened along one axis so that their width / height equals the panel's pixel ``aspect`` (equal scales)."""
    top, root_low = points[..., 1].max(), points[:, root, 1].min()
    bottom = max(points[..., 1].min(), root_low - 0.6 * (top - points[:, root, 1].mean()))
    left, right = points[..., 0].min(), points[..., 0].max()
    margin = 0.05 * max(top - bottom, right - left, 1e-6)
    width, height = right - left + 2 * margin, top - bottom + 2 * margin
    width, height = max(width, height * aspect), max(height, width / aspect)
    middle = (left + right) / 2
    return (middle - width / 2, middle + width / 2), (top + margin - height, top + margin)


def _check(positions, parents, fps, face, face_names) -> None:
    if positions.ndim != 3 or positions.shape[2] != 3 or len(positions) == 0 or not np.isfinite(positions).all():
        raise ValueError(f"render_video: positions must be (T >= 1, J, 3) finite values, got {positions.shape}")
    if len(parents) != positions.shape[1] or any(not -1 <= p < len(parents) for p in parents):
        raise ValueError(f"render_video: parents must give one index in -1..J-1 per joint (J={positions.shape[1]}), "
                         f"got {len(parents)} entries")
    if not fps > 0:
        raise ValueError(f"render_video: fps must be > 0, got {fps}")
    if face is not None and (face_names is None or face.shape != (len(positions), len(face_names))):
        raise ValueError(f"render_video: face must be (T={len(positions)}, F) with F face_names, got "
                         f"{face.shape} and {None if face_names is None else len(face_names)} names")


def shown_curves(face_names: Sequence[str], curves: Sequence[str] = MAIN_BLENDSHAPES) -> list[str]:
    """The blendshapes of ``curves`` that ``face_names`` holds; if none, its first four names."""
    return [n for n in curves if n in face_names] or list(face_names[:4])


def render_video(
    path: str | os.PathLike,
    positions: np.ndarray,
    parents: Sequence[int],
    fps: float,
    audio: np.ndarray | None = None,
    face: np.ndarray | None = None,
    face_names: Sequence[str] | None = None,
    sample_rate: int = 16000,
    curves: Sequence[str] = MAIN_BLENDSHAPES,
    axes: tuple[int, int] = (0, 1),
    size: tuple[int, int] = (960, 540),
    title: str = "",
) -> None:
    """Write an MP4 (T frames at ``fps``; audio track when ``audio`` (S,) at ``sample_rate`` is given); atomic.

    ``curves``: blendshapes plotted under a moving time cursor (those of ``face_names`` present; if none is,
    the first four names). ``size`` (width, height) in pixels, both even (H.264 4:2:0).
    """
    positions = np.asarray(positions, dtype=np.float64)
    face = None if face is None else np.asarray(face, dtype=np.float64)
    _check(positions, parents, fps, face, face_names)
    if size[0] % 2 or size[1] % 2:
        raise ValueError(f"render_video: size must be even (width, height) pixels, got {size}")
    points = positions[..., list(axes)]  # (T, J, 2)
    bones = [(j, p) for j, p in enumerate(parents) if p >= 0]
    figure = Figure(figsize=(size[0] / 100, size[1] / 100), dpi=100)
    canvas = FigureCanvasAgg(figure)
    panel = (0.02, 0.02, 0.96, 0.92) if face is None else (0.01, 0.02, 0.48, 0.92)
    body = figure.add_axes(panel)
    if face is not None:
        chart = figure.add_axes((0.57, 0.12, 0.41, 0.8))
        shown = shown_curves(face_names, curves)
        time = np.arange(len(face)) / fps
        for name in shown:
            chart.plot(time, face[:, list(face_names).index(name)], label=name, linewidth=1.2)
        chart.set(xlabel="time (s)", ylabel="blendshape weight", xlim=(0, max(time[-1], 1 / fps)))
        chart.legend(fontsize="small", loc="upper right")
        cursor = chart.axvline(0.0, color="black", linewidth=1.0, animated=True)
    root = int(np.flatnonzero(np.asarray(parents) < 0)[0])
    horizontal, vertical = _view_limits(points, root, panel[2] * size[0] / (panel[3] * size[1]))
    body.set(xlim=horizontal, ylim=vertical, xticks=[], yticks=[])
    body.set_title(title, fontsize="small")
    skeleton = LineCollection([], colors="tab:blue", linewidths=1.6, animated=True)
    body.add_collection(skeleton)
    (dots,) = body.plot([], [], "o", color="tab:red", markersize=1.8, animated=True)
    clock = body.text(0.02, 0.02, "", transform=body.transAxes, fontsize="small", animated=True)
    moving = [skeleton, dots, clock] + ([] if face is None else [cursor])
    canvas.draw()
    background = canvas.copy_from_bbox(figure.bbox)
    width, height = canvas.get_width_height()
    with tempfile.TemporaryDirectory() as scratch, atomic_path(path, suffix=".mp4") as temp:
        command = [imageio_ffmpeg.get_ffmpeg_exe(), "-y", "-hide_banner", "-loglevel", "error",
                   "-f", "rawvideo", "-pix_fmt", "rgba", "-s", f"{width}x{height}", "-r", f"{fps}", "-i", "-"]
        if audio is not None:
            track = np.zeros(round(len(positions) / fps * sample_rate), dtype=np.float32)
            wave = np.asarray(audio, dtype=np.float32).reshape(-1)[: len(track)]
            track[: len(wave)] = wave / max(1.0, float(np.abs(wave).max(initial=0.0)))
            track.astype("<f4").tofile(Path(scratch) / "audio.f32")
            command += ["-f", "f32le", "-ar", str(sample_rate), "-ac", "1", "-i", str(Path(scratch) / "audio.f32"),
                        "-c:a", "aac", "-b:a", "128k"]
        command += ["-c:v", "libx264", "-preset", "veryfast", "-crf", "23", "-pix_fmt", "yuv420p",
                    "-movflags", "+faststart", "-f", "mp4", str(temp)]
        with open(Path(scratch) / "ffmpeg.log", "w+") as log:
            # its own session: a Ctrl-C reaches only Python, which stops ffmpeg below (no "failed with 255")
            encoder = subprocess.Popen(command, stdin=subprocess.PIPE, stderr=log, start_new_session=True)
            try:
                for t in range(len(positions)):
                    canvas.restore_region(background)
                    skeleton.set_segments([points[t, [j, p]] for j, p in bones])
                    dots.set_data(points[t, :, 0], points[t, :, 1])
                    clock.set_text(f"{t / fps:6.2f} s")
                    if face is not None:
                        cursor.set_xdata([t / fps, t / fps])
                    for artist in moving:
                        artist.axes.draw_artist(artist)
                    encoder.stdin.write(canvas.buffer_rgba())
                encoder.stdin.close()
            except BrokenPipeError:
                pass
            except BaseException:  # KeyboardInterrupt, or a drawing error: ffmpeg would wait on its stdin forever
                encoder.kill()
                raise
            finally:
                code = encoder.wait()
            if code != 0:
                log.seek(0)
                raise RuntimeError(f"render_video({path}): ffmpeg failed with code {code}: {log.read()[-800:]}")
