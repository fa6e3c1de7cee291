"""What the embedded corpus' motion owes to its speech, measured without any hipkit model
(``hipkit.data.synth.properties``), and how long synthesis takes.

    python benchmarks/bench_corpus.py [--corpus DIR] [--minutes 35.2] [--redraws 4]

Synthesises the corpus into ``--corpus`` (default: a temporary folder; an existing corpus folder is measured as it
is, so a corpus written by an older generator can be measured too) and prints, over its takes:
- the dominant arm's rotation speed in words over that in pauses;
- the correlation of that speed with the audio energy (1 s smoothing), with the take's own audio and with another
  take's (each take paired with the next one);
- the phase oracle: a ridge regression trained on the train split predicts the dominant forearm's motion on the test
  split from the audio; correlation of the windows' A and F and the phase concordance of S, own vs another take's
  audio;
- the share of the arm's variance that the one-to-many choices hold (``--redraws`` motion draws of each test take's
  speech timeline; current generator only), and the phase concordance between two such draws (the ceiling of any
  predictor of S from speech).
"""
from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np

from hipkit.data.synth import DEFAULT_MINUTES, MANIFEST, VERSION, synthesize, take_streams
from hipkit.data.synth import motion, properties, styles, takes, timeline


def measure(root: Path, redraws: int) -> None:
    manifest = json.loads((root / MANIFEST).read_text())
    entries = manifest["takes"]
    loaded = {t["stem"]: properties.read_take(root / str(t["speaker"]) / t["stem"]) for t in entries}
    side = {t["stem"]: styles.SPEAKER_STYLES[t["speaker"]].dominant_hand for t in entries}
    stems = [t["stem"] for t in entries]
    ratios, own, other = [], [], []
    for i, stem in enumerate(stems):
        rows, audio, rate, words = loaded[stem]
        speed = properties.arm_speed(rows, side[stem])
        ratios.append(properties.speech_pause_speed_ratio(speed, words))
        own.append(properties.energy_correlation(speed, audio, rate))
        partner = loaded[stems[(i + 1) % len(stems)]]
        n = min(len(audio), len(partner[1]))
        other.append(properties.energy_correlation(speed[:n * properties.FPS // rate - 1], partner[1][:n], rate))
    print(f"corpus {root} (generator version {manifest['version']}, {len(stems)} takes)")
    print(f"arm speed in words / in pauses: median {np.median(ratios):.2f} (range {min(ratios):.2f}-{max(ratios):.2f})")
    print(f"corr(arm speed, audio energy), 1 s smoothing: own audio median {np.median(own):.2f}, "
          f"another take's {np.median(other):.2f}")

    def pairs(split: str, shift: int = 0) -> list:
        chosen = [t["stem"] for t in entries if t["split"] == split]
        out = []
        for i, stem in enumerate(chosen):
            rows, _, _, _ = loaded[stem]
            velocity = properties.forearm_velocity(rows, side[stem])
            _, audio, rate, _ = loaded[chosen[(i + shift) % len(chosen)]]
            frames = min(len(velocity), len(audio) * properties.POSE_FPS // rate)
            out.append((velocity[:frames], properties.audio_features(audio, rate, len(velocity))[:frames]))
        return out

    train = pairs("train")
    scores = {"own": properties.phase_oracle(train, pairs("test")),
              "another take's": properties.phase_oracle(train, pairs("test", shift=1))}
    for name, score in scores.items():
        print(f"phase oracle, {name} audio: corr A {score['A']:.3f}, corr F {score['F']:.3f}, "
              f"phase concordance S {score['S']:.3f}")
    if manifest["version"] != VERSION or redraws < 2:
        return
    shares, concordance = [], []
    for plan in (p for p in takes.plan_corpus(manifest["minutes"]) if p.split == "test"):
        speaker, emotion = styles.SPEAKER_STYLES[plan.speaker], styles.EMOTION_STYLES[plan.emotion]
        streams = take_streams(plan, manifest["seed"], 4 + redraws)
        line = timeline.make_timeline(streams[0], plan.duration, speaker, emotion, conversation=plan.kind == 1)
        draws = np.stack([motion.synthesize_motion(streams[k], line, plan.speaker, speaker, emotion)
                          for k in [2, *range(4, 4 + redraws - 1)]])
        shares.append(properties.choice_share(draws, speaker.dominant_hand))
        concordance.append(properties.redraw_phase_concordance(draws, speaker.dominant_hand))
    print(f"share of the dominant arm's variance held by the one-to-many choices ({redraws} draws of each test "
          f"take's speech): mean {np.mean(shares):.2f} (range {min(shares):.2f}-{max(shares):.2f})")
    print(f"phase concordance of the forearm's windows between two draws of the same speech (how far the speech "
          f"determines the phase S): mean {np.mean(concordance):.2f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--corpus", type=Path, default=None)
    parser.add_argument("--minutes", type=float, default=DEFAULT_MINUTES)
    parser.add_argument("--redraws", type=int, default=4)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        root = args.corpus or Path(tmp) / "embedded"
        if not (root / MANIFEST).is_file():
            start = time.perf_counter()
            synthesize(root, minutes=args.minutes, progress=False)
            print(f"synthesis of {args.minutes} minutes: {time.perf_counter() - start:.1f} s")
        measure(root, args.redraws)


if __name__ == "__main__":
    main()
