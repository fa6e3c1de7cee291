"""Audio loading: WAV / FLAC / MP3 (anything libsndfile reads) -> mono float32 at 16 kHz.

BEAT loads audio with ``librosa.load(wav, sr=16000)`` (docs/FORMATS.md §5.1): channels averaged to mono, then
resampled with librosa's default ``soxr_hq``. ``load_wave`` does the same steps with soundfile for decoding and
``librosa.resample(res_type="soxr_hq")`` (the resampler ``librosa.load`` uses; no warnings, no audioread), so a
16 kHz file gives exactly its samples and other rates match ``librosa.load``.

Errors (ValueError naming the file): missing or empty file, a WAV whose data chunk is shorter than its header
declares (libsndfile would silently read the truncated part), undecodable data, zero samples, NaN/inf samples.
"""
from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import soundfile as sf

SAMPLE_RATE = 16000


def _check_wav_chunks(path: Path, size: int) -> None:
    """Raise if a RIFF/WAVE file's ``data`` chunk declares more bytes than the file holds."""
    with open(path, "rb") as handle:
        head = handle.read(12)
        if len(head) < 12 or head[:4] != b"RIFF" or head[8:12] != b"WAVE":
            return  # not plain RIFF/WAVE (RF64, W64, ...): leave it to libsndfile
        position = 12
        while position + 8 <= size:
            handle.seek(position)
            chunk_id, chunk_size = struct.unpack("<4sI", handle.read(8))
            if chunk_id == b"data":
                available = size - position - 8
                if chunk_size not in (0, 0xFFFFFFFF) and chunk_size > available:
                    raise ValueError(f"{path}: truncated WAV, the header declares {chunk_size} bytes of audio "
                                     f"but the file holds {available}")
                return
            position += 8 + chunk_size + (chunk_size & 1)
        raise ValueError(f"{path}: WAV file has no 'data' chunk (truncated or corrupt)")


def load_wave(path: Path, sample_rate: int = SAMPLE_RATE) -> np.ndarray:
    """Audio file -> (S,) float32 mono waveform at ``sample_rate`` (channels averaged, soxr_hq resampling)."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{path}: audio file not found")
    size = path.stat().st_size
    if size == 0:
        raise ValueError(f"{path}: audio file is empty (0 bytes)")
    _check_wav_chunks(path, size)
    try:
        wave, rate = sf.read(path, dtype="float32", always_2d=True)
    except (sf.LibsndfileError, RuntimeError, TypeError) as error:
        raise ValueError(f"{path}: cannot decode audio ({error}); expected WAV, FLAC or MP3") from None
    if wave.shape[0] == 0:
        raise ValueError(f"{path}: audio file holds no samples")
    if not np.isfinite(wave).all():
        raise ValueError(f"{path}: audio contains {int((~np.isfinite(wave)).sum())} NaN/inf sample(s)")
    mono = wave.mean(axis=1, dtype=np.float32)
    if rate != sample_rate:
        import librosa  # imported lazily: slow to import and only needed for resampling

        mono = librosa.resample(mono, orig_sr=rate, target_sr=sample_rate, res_type="soxr_hq").astype(np.float32)
    return mono
