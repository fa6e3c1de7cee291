"""Speech-like waveform of a timeline: 16 kHz mono float in [-1, 1], ``synthesize_speech(...) -> (N,)``.

Source-filter synthesis, syllable by syllable:

- Pitch contour (control rate 200 Hz): speaker f0 shifted by the emotion's ``pitch_shift`` semitones, a
  declination from +1 to -1.5 semitones over each phrase, a Gaussian bump (70 ms) of ``accent * pitch_range *
  range_scale`` semitones 40 ms after each accented vowel onset, and smoothed jitter scaled by the emotion.
- Voiced source: a sawtooth at that pitch (phase = running sum of f0), gated by a per-syllable loudness envelope
  (20 ms attack at the vowel onset, 40 ms release; sonorant onsets voiced at 0.3 of the vowel level).
- Vowel colour: each syllable's voiced segment goes through a parallel bank of three resonators at its vowel's
  formants (``lexicon.VOWELS``, scaled by the speaker's ``formant_scale``; gains 1, 0.6, 0.3), rescaled to the
  source's loudness times 0.6 + 0.4 * jaw opening (open vowels are louder, as in speech).
- Consonants: fricative onsets are high-passed noise (> 3 kHz) over the onset; plosive onsets are a silent closure
  followed by a 15 ms band-passed noise burst before the vowel.
- A -54 dB noise floor everywhere (so pauses are quiet, not digital zero); the file is scaled so that its
  peak magnitude is ``speaker.loudness * emotion.energy`` (at most 0.95).
"""
from __future__ import annotations

import numpy as np
from scipy import signal

from .lexicon import FORMANTS, FRICATIVE, OPENING, PLOSIVE, SONORANT
from .styles import EmotionStyle, SpeakerStyle
from .timeline import Timeline

SAMPLE_RATE = 16000
_CONTROL_STEP = 0.005
_FORMANT_BANDWIDTHS = (80.0, 100.0, 150.0)
_FORMANT_GAINS = (1.0, 0.6, 0.3)


def pitch_contour(rng: np.random.Generator, timeline: Timeline, speaker: SpeakerStyle, emotion: EmotionStyle,
                  times: np.ndarray) -> np.ndarray:
    """(T,) f0 in Hz at ``times`` (seconds)."""
    control = np.arange(0.0, timeline.duration + _CONTROL_STEP, _CONTROL_STEP)
    semitones = np.full(len(control), emotion.pitch_shift)
    for start, end in timeline.phrases:
        inside = (control >= start) & (control <= end)
        semitones[inside] += 1.0 - 2.5 * (control[inside] - start) / max(end - start, 1e-3)
    accented = timeline.syl_accent > 0
    centres = timeline.syl_nucleus[accented] + 0.04
    heights = timeline.syl_accent[accented] * speaker.pitch_range * emotion.range_scale
    semitones += (heights[None, :] * np.exp(-0.5 * ((control[:, None] - centres[None, :]) / 0.07) ** 2)).sum(1)
    jitter = np.convolve(rng.standard_normal(len(control)), np.ones(12) / np.sqrt(12), mode="same")
    semitones += 0.3 * emotion.jitter * jitter
    return speaker.f0 * 2.0 ** (np.interp(times, control, semitones) / 12.0)


def _ramp_envelope(length: int, attack: int, release: int) -> np.ndarray:
    """(length,) raised-cosine attack, flat top, raised-cosine release."""
    envelope = np.ones(length)
    attack, release = min(attack, length // 2), min(release, length - length // 2)
    envelope[:attack] = 0.5 - 0.5 * np.cos(np.pi * np.arange(attack) / max(attack, 1))
    envelope[length - release:] = 0.5 + 0.5 * np.cos(np.pi * np.arange(release) / max(release, 1))
    return envelope


def _resonator_bank(frequencies: np.ndarray) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """Peak filters (b, a, gain) at ``frequencies`` Hz (kept below Nyquist)."""
    bank = []
    for frequency, bandwidth, gain in zip(frequencies, _FORMANT_BANDWIDTHS, _FORMANT_GAINS):
        frequency = min(frequency, 0.45 * SAMPLE_RATE)
        b, a = signal.iirpeak(frequency, frequency / bandwidth, fs=SAMPLE_RATE)
        bank.append((b, a, gain))
    return bank


def synthesize_speech(rng: np.random.Generator, timeline: Timeline, speaker: SpeakerStyle,
                      emotion: EmotionStyle) -> np.ndarray:
    """(N,) float32 waveform, N = round(duration * 16000)."""
    count = int(round(timeline.duration * SAMPLE_RATE))
    times = np.arange(count) / SAMPLE_RATE
    f0 = pitch_contour(rng, timeline, speaker, emotion, times)
    phase = np.cumsum(f0) / SAMPLE_RATE
    source = 2.0 * (phase - np.floor(phase)) - 1.0
    white = rng.standard_normal(count)
    hiss = signal.sosfilt(signal.butter(2, 3000.0, "highpass", fs=SAMPLE_RATE, output="sos"), white)
    burst = signal.sosfilt(signal.butter(2, (1000.0, 5000.0), "bandpass", fs=SAMPLE_RATE, output="sos"), white)
    out = 0.002 * white
    ring = int(0.03 * SAMPLE_RATE)
    banks = [_resonator_bank(formants * speaker.formant_scale) for formants in FORMANTS]
    for start, nucleus, end, vowel, onset, gain in zip(
            timeline.syl_start, timeline.syl_nucleus, timeline.syl_end, timeline.syl_vowel, timeline.syl_onset,
            timeline.syl_gain):
        i0, i1, i2 = (min(count, int(round(x * SAMPLE_RATE))) for x in (start, nucleus, end))
        voiced_from = i0 if onset == SONORANT else i1
        if i2 - voiced_from < 8:
            continue
        envelope = _ramp_envelope(i2 - voiced_from, int(0.02 * SAMPLE_RATE), int(0.04 * SAMPLE_RATE))
        if onset == SONORANT:
            envelope[: i1 - i0] *= 0.3
        segment = np.zeros(i2 - voiced_from + ring)
        segment[: i2 - voiced_from] = source[voiced_from:i2] * envelope * gain
        voiced = sum(g * signal.lfilter(b, a, segment) for b, a, g in banks[vowel])
        # Same loudness for every vowel colour, then open vowels louder (intrinsic intensity, as in speech).
        voiced *= np.sqrt(np.mean(segment**2) / max(np.mean(voiced**2), 1e-12)) * (0.6 + 0.4 * OPENING[vowel])
        stop = min(count, voiced_from + len(segment))
        out[voiced_from:stop] += voiced[: stop - voiced_from]
        if onset == FRICATIVE and i1 - i0 > 8:
            out[i0:i1] += 0.25 * gain * hiss[i0:i1] * _ramp_envelope(i1 - i0, (i1 - i0) // 3, (i1 - i0) // 3)
        elif onset == PLOSIVE:
            b0 = max(i0, i1 - int(0.015 * SAMPLE_RATE))
            out[b0:i1] += 0.5 * gain * burst[b0:i1] * np.exp(-np.arange(i1 - b0) / (0.005 * SAMPLE_RATE))
    target = min(0.95, speaker.loudness * emotion.energy)
    out *= target / max(np.abs(out).max(), 1e-9)
    return np.clip(out, -1.0, 1.0).astype(np.float32)
