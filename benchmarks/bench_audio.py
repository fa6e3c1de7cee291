"""Throughput of ``LibrosaFeatures`` in seconds of audio per second of compute, against two references.

References, timed in the same run on the same synthetic speech-like signal (harmonic voice with a gliding f0,
syllable-rate amplitude modulation, noise):

- ``mfcc alone``: ``librosa.feature.mfcc`` from the waveform (13 coefficients, same STFT size and hop): a lower
  bound for the content part, without deltas, prosody or pose-rate pooling;
- ``unshared pipeline``: the same features as LibrosaFeatures but each librosa call starts from the waveform
  (mfcc, delta, rms, onset_strength, yin), i.e. three STFTs instead of one.

Usage: ``python benchmarks/bench_audio.py [--seconds 60] [--repeats 5]`` (the first call of each, which pays
numba's JIT, is not timed).
"""
from __future__ import annotations

import argparse
import time

import librosa
import numpy as np

from hipkit.audio.librosa_features import HOP, N_FFT, PITCH_FRAME, PITCH_HOP, LibrosaFeatures

SR = 16000


def speech_like(seconds: float, seed: int = 0) -> np.ndarray:
    t = np.arange(int(seconds * SR)) / SR
    f0 = 140 + 40 * np.sin(2 * np.pi * 0.3 * t)
    phase = 2 * np.pi * np.cumsum(f0) / SR
    voice = sum(np.sin(k * phase) / k for k in range(1, 8))
    envelope = 0.5 * (1 + np.sin(2 * np.pi * 4 * t)) ** 2
    noise = 0.02 * np.random.default_rng(seed).standard_normal(t.size)
    return (0.1 * envelope * voice + noise).astype(np.float32)


def mfcc_alone(wave: np.ndarray) -> np.ndarray:
    return librosa.feature.mfcc(y=wave, sr=SR, n_mfcc=13, n_fft=N_FFT, hop_length=HOP, n_mels=64)


def unshared_pipeline(wave: np.ndarray) -> list[np.ndarray]:
    mfcc = mfcc_alone(wave)
    return [
        mfcc,
        librosa.feature.delta(mfcc, order=1, mode="nearest"),
        librosa.feature.delta(mfcc, order=2, mode="nearest"),
        librosa.feature.rms(y=wave, frame_length=N_FFT, hop_length=HOP),
        librosa.onset.onset_strength(y=wave, sr=SR, n_fft=N_FFT, hop_length=HOP, n_mels=64),
        librosa.yin(y=wave, fmin=65.0, fmax=500.0, sr=SR, frame_length=PITCH_FRAME, hop_length=PITCH_HOP),
    ]


def best_time(run, repeats: int) -> float:
    run()  # warm-up (numba JIT, FFT plans)
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        run()
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    wave = speech_like(args.seconds)
    encoder = LibrosaFeatures()
    n_frames = int(args.seconds * encoder.fps)
    timings = {
        f"LibrosaFeatures (D={encoder.dim})": best_time(lambda: encoder.encode(wave, n_frames), args.repeats),
        "mfcc alone (D=13)": best_time(lambda: mfcc_alone(wave), args.repeats),
        "unshared pipeline (same features)": best_time(lambda: unshared_pipeline(wave), args.repeats),
    }
    ours = next(iter(timings.values()))
    print(f"{args.seconds:g} s of 16 kHz audio, best of {args.repeats}")
    print(f"{'method':36s} {'ms':>8s} {'audio s / s':>12s} {'time / ours':>12s}")
    for name, seconds in timings.items():
        print(f"{name:36s} {1000 * seconds:8.1f} {args.seconds / seconds:12.0f} {seconds / ours:12.2f}")


if __name__ == "__main__":
    main()
