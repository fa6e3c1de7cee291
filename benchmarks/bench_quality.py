"""Quality of a trained run on the embedded corpus, against reference baselines scored by the same evaluator.

    python benchmarks/bench_quality.py --run runs/hip_full

Prints, on the test split (whole files, BEAT's protocol):
- FGD / SRGR / Diversity / BeatAlign / LAD / FAD of the run's model;
- FGD of the references: a constant mean pose, real training motion paired with the wrong (test) audio (``--pairings``
  different assignments of training takes to test takes, default 4: the spread shows the FGD's sampling noise), and,
  on the embedded corpus, "same speech, motion redrawn": each test take's motion synthesised again from the same
  speech timeline (same words, accents, gestures and emotion) with fresh random draws for what speech does not
  determine (the periodic phases, their drift, the noise). That is a sample of the true motion given the speech,
  i.e. what a perfect speech-driven generator would output (FGD near 0 up to sampling noise); and "mean of N
  redraws" (``--redraws``, default 32), the Monte-Carlo conditional mean E[motion | speech]: what a perfect
  deterministic regression model (HIP is one: it does not sample) converges to under an L2 loss. The mean of N
  draws keeps 1/N of the speech-independent variance, so its FGD rises towards the true conditional mean's as N
  grows (it is an optimistic bound for small N);
- BeatAlign of the generated motion vs the same motion shifted in time against its audio, and, for the real test
  motion and the generated motion at every shift of ``--sweep`` (seconds), BeatAlign and hipkit's own measure
  SpeechMotionCorr / SpeechMotionLag (``hipkit.metrics.speech_motion``, not an official metric): a measure that
  sees speech-motion alignment peaks at 0 for the real motion, and SpeechMotionLag follows the shift;
- LAD of the face generator vs a constant mean face.
"""
from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import torch
import yaml
from jsonargparse import ArgumentParser

from hipkit.generation.loading import load_system
from hipkit.registry import load_plugins
from hipkit.systems.evaluation import GestureEvaluation


def build_datamodule(config_path: Path):
    load_plugins()
    import lightning as L

    parser = ArgumentParser(exit_on_error=False)
    parser.add_argument("--data", type=L.LightningDataModule)
    data = yaml.safe_load(config_path.read_text())["data"]
    dm = parser.instantiate_classes(parser.parse_object({"data": data})).data
    dm.prepare_data()
    dm.setup("fit")
    dm.setup("test")
    return dm


def redrawn_motion(dm, stem: str, folder: Path, draw: int = 0) -> torch.Tensor:
    """(N, 141) normalised pose of embedded test take ``stem`` synthesised again from its speech timeline with
    another motion random stream, number ``draw`` (``take_streams``: the timeline is stream 0, the corpus' motion
    stream 2; redraws use streams 4, 5, ...)."""
    from hipkit.data.beat import MOTION_FPS, read_beat_pose
    from hipkit.data.bvh import write_bvh
    from hipkit.data.synth import motion, rest_pose, styles, take_streams, takes, timeline

    plan = next(p for p in takes.plan_corpus(dm.synth_minutes) if p.stem == stem)
    speaker, emotion = styles.SPEAKER_STYLES[plan.speaker], styles.EMOTION_STYLES[plan.emotion]
    streams = take_streams(plan, dm.seed, 5 + draw)
    speech = timeline.make_timeline(streams[0], plan.duration, speaker, emotion, conversation=plan.kind == 1)
    rows = motion.synthesize_motion(streams[4 + draw], speech, plan.speaker, speaker, emotion)
    path = folder / f"{stem}.bvh"
    write_bvh(path, rest_pose.beat_skeleton(speaker.body_scale), rows, 1.0 / MOTION_FPS)
    pose = torch.from_numpy(read_beat_pose(path, source_fps=MOTION_FPS)[0]).float()
    return dm.stats.normalize_pose(pose)


def shift_in_time(pose: torch.Tensor, frames: int) -> torch.Tensor:
    """(B, T, D) pose delayed by ``frames`` (> 0) or advanced (< 0), the edge frame held; same length."""
    if frames > 0:
        return torch.cat([pose[:, :1].expand(-1, frames, -1), pose[:, :-frames]], dim=1)
    if frames < 0:
        return torch.cat([pose[:, -frames:], pose[:, -1:].expand(-1, -frames, -1)], dim=1)
    return pose


SWEPT = ("BeatAlign", "SpeechMotionCorr", "SpeechMotionLag")


def shift_sweep(dm, source, shifts: list[float], mode: str) -> dict[str, list[float]]:
    """{name: one value per shift} for the ``SWEPT`` measures of the test split, with ``source(i, batch)``'s pose
    (normalised, (1, T, 141)) shifted by each of ``shifts`` seconds (``shift_in_time``; > 0 = motion late)."""
    values: dict[str, list[float]] = {name: [] for name in SWEPT}
    for seconds in shifts:
        evaluation = GestureEvaluation(dm.stats, dm.face_names, None, beat_align=True, mode=mode)
        for i, batch in enumerate(dm.test_dataloader()):
            pose = shift_in_time(source(i, batch)["pose"], round(seconds * dm.pose_fps))
            evaluation.update({"pose": pose}, batch)
        scores = evaluation.compute()
        for name in SWEPT:
            values[name].append(scores[name])
    return values


def score(system, dm, make_output, mode: str) -> dict[str, float]:
    evaluation = GestureEvaluation(dm.stats, dm.face_names, system.fgd, beat_align=True, mode=mode)
    for i, batch in enumerate(dm.test_dataloader()):
        evaluation.update(make_output(i, batch), batch)
    return evaluation.compute()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", type=Path, required=True, help="run folder with config.yaml and checkpoints/")
    parser.add_argument("--shift", type=float, default=0.5, help="time shift (s) of the BeatAlign reference")
    parser.add_argument("--metrics_mode", choices=["official", "corrected"], default=None,
                        help="metric variants (default: the run's metrics_mode); e.g. corrected BeatAlign scores hands")
    parser.add_argument("--redraws", type=int, default=32, help="motion redraws averaged for the conditional mean")
    parser.add_argument("--pairings", type=int, default=4, help="assignments of training takes to test audio")
    parser.add_argument("--sweep", type=lambda text: [float(v) for v in text.split(",")],
                        default=[-1.0, -0.5, -0.25, -0.13, 0.0, 0.13, 0.25, 0.5, 1.0],
                        help="comma-separated time shifts (s) for the alignment sweep")
    args = parser.parse_args()
    loaded = load_system(args.run / "checkpoints" / "last.ckpt", args.run / "config.yaml")
    system, dm = loaded.system, build_datamodule(args.run / "config.yaml")
    train_tracks = dm.train_dataloader().dataset.tracks

    @torch.no_grad()
    def model(i, batch):
        return system.predict_step(batch)

    def mean_pose(i, batch):
        return {"pose": torch.zeros_like(batch["pose"]), "face": torch.zeros_like(batch["face"])}

    def wrong_audio(pairing: int):
        def output(i, batch):  # a real training take (another speaker's, another time) tiled to the length
            poses = torch.from_numpy(train_tracks[(7 * i + pairing) % len(train_tracks)].frames["pose"])
            frames = batch["pose"].shape[1]
            return {"pose": poses.repeat(-(-frames // len(poses)), 1)[:frames][None].float()}
        return output

    test_stems = [track.name for track in dm.test_dataloader().dataset.tracks]
    scratch = Path(tempfile.mkdtemp(prefix="hipkit-redrawn-"))

    def redrawn(i, batch):
        pose = redrawn_motion(dm, test_stems[i], scratch)[: batch["pose"].shape[1]]
        return {"pose": pose[None]}

    def conditional_mean(i, batch):
        draws = [redrawn_motion(dm, test_stems[i], scratch, k)[: batch["pose"].shape[1]] for k in range(args.redraws)]
        return {"pose": torch.stack(draws).mean(0)[None]}

    mode = args.metrics_mode or system.metrics_mode
    print(f"metrics_mode: {mode}")
    outputs = {}

    def cached_model(i, batch):
        outputs[i] = model(i, batch)
        return outputs[i]

    def shifted(source, seconds: float):
        return lambda i, batch: {"pose": shift_in_time(source(i, batch)["pose"], round(seconds * dm.pose_fps))}

    rows = {
        type(system).__name__: score(system, dm, cached_model, mode),
        "mean pose": score(system, dm, mean_pose, mode),
        **{f"real motion, wrong audio {j}": score(system, dm, wrong_audio(j), mode) for j in range(args.pairings)},
        "same speech, motion redrawn": score(system, dm, redrawn, mode),
        f"mean of {args.redraws} redraws": score(system, dm, conditional_mean, mode),
        f"generated, shifted {args.shift:g} s": score(system, dm, shifted(lambda i, b: outputs[i], args.shift), mode),
    }
    names = sorted({k for r in rows.values() for k in r})
    widths = {n: max(11, len(n) + 2) for n in names}
    print(f"{'':30s}" + "".join(f"{n:>{widths[n]}s}" for n in names))
    for label, values in rows.items():
        print(f"{label:30s}" + "".join(f"{values[n]:{widths[n]}.4f}" if n in values else f"{'-':>{widths[n]}s}"
                                       for n in names))

    print(f"\nWith the motion shifted against its audio by (s) (BeatAlign {mode}; SpeechMotion: hipkit's measure):")
    print(f"{'':40s}" + "".join(f"{v:>8g}" for v in args.sweep))
    for label, source in (("real test motion", lambda i, batch: {"pose": batch["pose"]}),
                          (type(system).__name__, lambda i, batch: outputs[i])):
        for name, values in shift_sweep(dm, source, args.sweep, mode).items():
            print(f"{label + ', ' + name:40s}" + "".join(f"{v:8.4f}" for v in values))


if __name__ == "__main__":
    main()
