"""Sampling systems on their datasets' layouts: A2G, TalkSHOW and DiffSHEG on BEAT's, EMAGE, MambaTalk and ProbTalk
on BEAT2's; parameter counts, training-step time vs an LSTM(256) step, and generation speed for long audio.

    python benchmarks/bench_generative.py [--systems a2g,talkshow,diffsheg,emage,mambatalk,probtalk] [--batch 64]
        [--seconds 60] [--threads 1] [--repeats 3] [--audio-dim 42] [--official]

Layouts (``LAYOUTS``; each system runs on its own, in one table per layout, against that layout's LSTM):

- BEAT (``a2g``, ``talkshow``, ``diffsheg``): 15 fps, training windows of 34 frames, pose 141, face 51; batch keys
  ``audio_features``, ``speaker`` (< 30), ``pose``, ``face``.
- BEAT2 (``emage``, ``mambatalk``, ``probtalk``; ``Beat2DataModule``): 30 fps, training windows of 64 frames (the
  DataModule's ``pose_length``), pose 333, face 100 (FLAME); batch keys ``audio_features``, ``word`` (ids < 512, the
  recipes' vocabulary), ``speaker`` (< 25, the official EMAGE / MambaTalk embeddings), ``pose``, ``face``.

Sizes: "cpu" = the widths of ``recipes/<system>.yaml``; "official" = the released configurations (the class
defaults; TalkSHOW's VQs at hidden 1024, code dim 64, 2048 codes; EMAGE's and MambaTalk's vocabulary 11195 and their
part stages at the release's VQ sizes; ProbTalk's PQ-VAE at hidden 1024, 4 x 128 codes of 128 channels), as
documented in each recipe header. Both are built untrained (random init, fixed seed: the cost does not depend on the
weights) without the FGD stage. The official sizes are always counted; they are only timed with ``--official``
(slow on a CPU).

1. params: all parameters and the trainable ones (TalkSHOW's two VQ-VAEs, EMAGE's and MambaTalk's five part stages
   and ProbTalk's PQ-VAE are frozen stages of the system), at ``--audio-dim`` (the recipe headers quote the official
   BEAT counts at ``--audio-dim 64``, the release's log-mel, and the BEAT2 counts at 42).
2. step: one training step (forward, ``losses``, backward, gradient-norm clip where the system clips, Adam step) on
   a random batch of ``--batch`` x the layout's window (the layout's keys above, ``--audio-dim`` audio features),
   interleaved (LSTM, system, LSTM, ...) with the reference: a 1-layer ``nn.LSTM(audio_dim, 256)`` -> ``Linear(256,
   pose)`` (the layout's pose width) with an MSE loss and Adam on the same input, so that load from other processes
   on shared cores affects both alike. For TalkSHOW the step is the system's (code prior + audio encoder + face, VQs
   frozen); its two VQ-VAE stages are timed too (``talkshow/body_vq``, ``talkshow/hand_vq``: their loss on the first
   32 frames). EMAGE's and MambaTalk's step runs their three passes (full generation, masked gestures without and
   with words; mask ratio 0.05, epoch 0); ProbTalk's the masked-code cross-entropy and the refiner's loss.
3. generation: ``predict_step`` in eval mode under ``torch.no_grad()`` on one batch of 1 x (``--seconds`` x the
   layout's fps) frames of audio features (and, on BEAT2, words): A2G samples its specific code from noise, TalkSHOW
   samples the code image from its prior (temperature 1) and decodes it, DiffSHEG runs DDIM (its ``ddim_steps``, 25)
   outpainting the whole length in windows of 34 frames with an overlap of 4. EMAGE and MambaTalk decode
   deterministically (argmax codes, the face's nearest code) in windows of 64 frames, each seeded by the previous
   one's last 4 decoded frames, then the frozen part decoders and global motion; ProbTalk samples each window (CPU 64
   frames, overlap 16; official 176, overlap 32) by 8 iterations of masked decoding, then the PQ-VAE decoder and the
   refiner. The reference is the LSTM's forward on the same input. Real-time factor (RTF) = generation seconds /
   audio seconds (< 1: faster than real time).

Each timed call runs ``--repeats`` times after one untimed warm-up; min and median wall times are printed, with the
ratios system / LSTM of the minima. The 1-minute load average is printed at the start and the end.
"""
from __future__ import annotations

import argparse
import copy
import math
import os
import statistics
import time
import warnings
from dataclasses import dataclass
from typing import Callable

import torch
from torch import nn

from hipkit.components.global_motion import GlobalMotion
from hipkit.components.pq_vae import PQVAE1D
from hipkit.components.vqvae import VQVAE1D, WindowVQVAE1D
from hipkit.systems.a2g import A2G
from hipkit.systems.diffsheg import DiffSHEG
from hipkit.systems.emage import EMAGE
from hipkit.systems.mambatalk import MambaTalk
from hipkit.systems.probtalk import ProbTalk
from hipkit.systems.talkshow import TalkSHOW


@dataclass(frozen=True)
class Layout:
    """What the benchmark draws of a DataModule's batches: rates, widths and id ranges (``vocab`` None: no words)."""

    name: str
    fps: int
    frames: int
    pose: int
    face: int
    speakers: int
    vocab: int | None = None


BEAT = Layout("BEAT", fps=15, frames=34, pose=141, face=51, speakers=30)
BEAT2 = Layout("BEAT2", fps=30, frames=64, pose=333, face=100, speakers=25, vocab=512)
LAYOUTS = {"a2g": BEAT, "talkshow": BEAT, "diffsheg": BEAT, "emage": BEAT2, "mambatalk": BEAT2, "probtalk": BEAT2}
PART_CODER = dict(vocab_size=BEAT2.vocab, speakers=30, hidden=128, audio_f=64, motion_f=64, face_layers=2,
                  word_layers=2, motion_layers=1)  # recipes/{emage,mambatalk}.yaml
PARTS = {"cpu": dict(hidden=64, code_dim=64, residual_layers=1, lower_layers=2, motion_hidden=64, motion_layers=2),
         "official": dict(hidden=256, code_dim=256, residual_layers=2, lower_layers=4, motion_hidden=256,
                          motion_layers=6)}  # EMAGE's cnn_vqvae_*_30.yaml
CPU = {  # keep in step with recipes/*.yaml
    "a2g": dict(audio_widths=(64, 64, 48, 48, 32), motion_widths=(128, 128, 64, 64, 32),
                decoder_widths=(32, 64, 64, 128, 128)),
    "talkshow": dict(vq={}, audio_hidden=64, prior_layers=6, prior_width=64, face_width=64),
    "diffsheg": dict(audio_width=32, audio_latent=64, d_model=64, layers=2, heads=4, ff=128),
    "emage": dict(parts=PARTS["cpu"], **PART_CODER),
    "mambatalk": dict(parts=PARTS["cpu"], **PART_CODER),
    "probtalk": dict(pq_vae=dict(hidden=128, code_dim=64, codes=128, groups=4), audio_hidden=64, context_hidden=64,
                     width=64, layers=2, heads=4, refiner_width=64, refiner_layers=2, window=64, overlap=16,
                     context_frames=16),
}
OFFICIAL = {"a2g": {}, "talkshow": dict(vq=dict(hidden=1024, code_dim=64, codes=2048)), "diffsheg": {},
            "emage": dict(parts=PARTS["official"], vocab_size=11195),
            "mambatalk": dict(parts=PARTS["official"], vocab_size=11195),
            "probtalk": dict(pq_vae=dict(hidden=1024, code_dim=512, codes=128, groups=4))}


def emage_parts(hidden: int, code_dim: int, residual_layers: int, lower_layers: int, motion_hidden: int,
                motion_layers: int) -> tuple[nn.Module, ...]:
    """EMAGE's five part stages (face_vq, upper_vq, hands_vq, lower_vq, global_motion), 256 frame-rate codes each."""
    vq = dict(hidden=hidden, code_dim=code_dim, codes=256, downsample=1)
    return (VQVAE1D("beat2", "jaw", residual_layers=residual_layers, face_dim=BEAT2.face, **vq),
            VQVAE1D("beat2", "upper", residual_layers=residual_layers, **vq),
            VQVAE1D("beat2", "hands", residual_layers=residual_layers, **vq),
            VQVAE1D("beat2", ["lower", "translation"], residual_layers=lower_layers, **vq),
            GlobalMotion("beat2", motion_hidden, motion_layers))


def build(name: str, size: str, audio_dim: int) -> nn.Module:
    kwargs = dict((CPU if size == "cpu" else OFFICIAL)[name])
    if name == "a2g":
        return A2G(audio_dim, **kwargs)
    if name == "diffsheg":
        return DiffSHEG(audio_dim, face_dim=BEAT.face, **kwargs)
    if name in ("emage", "mambatalk"):
        return (EMAGE if name == "emage" else MambaTalk)(*emage_parts(**kwargs.pop("parts")), audio_dim, **kwargs)
    if name == "probtalk":
        pq_vae = PQVAE1D("beat2", downsample=8, face_dim=BEAT2.face, **kwargs.pop("pq_vae"))
        return ProbTalk(pq_vae, audio_dim, face_dim=BEAT2.face, **kwargs)
    vq = kwargs.pop("vq")
    body, hands = WindowVQVAE1D("beat", "body", **vq), WindowVQVAE1D("beat", "hands", **vq)
    return TalkSHOW(body, hands, audio_dim, face_dim=BEAT.face, **kwargs)


def random_batch(layout: Layout, b: int, t: int, audio_dim: int, pose: bool = True) -> dict[str, torch.Tensor]:
    """The DataModule's keys the layout's systems read: audio features, speaker, words where the layout has a
    vocabulary, and (for training) pose and face."""
    batch = {"audio_features": torch.randn(b, t, audio_dim), "speaker": torch.randint(0, layout.speakers, (b,))}
    if layout.vocab is not None:
        batch["word"] = torch.randint(0, layout.vocab, (b, t))
    if pose:
        batch |= {"pose": torch.randn(b, t, layout.pose), "face": torch.randn(b, t, layout.face)}
    return batch


def timed(fn: Callable[[], object]) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def interleaved(fns: dict[str, Callable[[], object]], repeats: int) -> dict[str, list[float]]:
    """One untimed warm-up of each, then ``repeats`` rounds calling each once in turn; wall seconds per call."""
    for fn in fns.values():
        fn()
    times: dict[str, list[float]] = {key: [] for key in fns}
    for _ in range(repeats):
        for key, fn in fns.items():
            times[key].append(timed(fn))
    return times


def optimizer_step(parameters: list[nn.Parameter], loss: Callable[[], torch.Tensor],
                   clip: float | None = None) -> Callable[[], None]:
    optimizer = torch.optim.Adam(parameters, lr=1e-4)

    def step() -> None:
        optimizer.zero_grad()
        loss().backward()
        if clip is not None:
            torch.nn.utils.clip_grad_norm_(parameters, clip)
        optimizer.step()
    return step


def system_steps(name: str, model: nn.Module, batch: dict) -> dict[str, Callable[[], None]]:
    """The system's training step, and for TalkSHOW also its two VQ-VAE stages' steps."""
    model.train()
    model.freeze_stages()
    trainable = [p for p in model.parameters() if p.requires_grad]
    steps = {name: optimizer_step(trainable, lambda: model.losses(batch, model(batch), "train")["loss"],
                                  model.gradient_clip)}
    if name == "talkshow":
        frames = LAYOUTS[name].frames
        for stage in ("body_vq", "hand_vq"):
            vq = copy.deepcopy(getattr(model, stage)).requires_grad_(True).train()  # alone, as its stage trains
            pose = vq.group_channels(batch["pose"][:, :frames // vq.downsample * vq.downsample])
            steps[f"{name}/{stage}"] = optimizer_step(list(vq.parameters()), lambda vq=vq, pose=pose: vq.loss(pose)[0])
    return steps


def windows(frames: int, window: int, overlap: int) -> int:
    """How many windows of ``window`` frames, each overlapping the previous by ``overlap``, cover ``frames``."""
    return 1 + math.ceil(max(frames - window, 0) / (window - overlap))


def generation_note(name: str, size: str, model: nn.Module, frames: int) -> str | None:
    """How the system generated ``frames`` frames (None for A2G and TalkSHOW: one pass over the clip)."""
    if name == "diffsheg":
        how = (f"outpainting {frames} frames in windows of {model.window}, overlap {model.overlap}"
               if frames > model.window else f"one window ({frames} <= {model.window} frames, no outpainting)")
        return f"diffsheg/{size}: DDIM {model.ddim_steps} steps (of {model.diffusion.steps}), {how}"
    if name in ("emage", "mambatalk"):
        count = windows(frames, model.pose_length, model.pre_frames)
        return (f"{name}/{size}: deterministic (argmax codes), {count} windows of {model.pose_length} frames, each "
                f"after the first seeded by {model.pre_frames} decoded frames")
    if name == "probtalk":
        padded = math.ceil(frames / model.downsample) * model.downsample
        count = windows(padded, model.window, model.overlap)
        return (f"probtalk/{size}: {model.iterations} masked-decoding iterations per window, {count} windows of "
                f"{model.window} frames, overlap {model.overlap} ({frames} frames padded to {padded})")
    return None


def summary(times: list[float]) -> tuple[float, float]:
    return min(times), statistics.median(times)


def measure(layout: Layout, names: list[str], args: argparse.Namespace) -> tuple[list[dict], list[str], int]:
    """The layout's systems at both sizes against its LSTM(256): (table rows, generation notes, generated frames)."""
    torch.manual_seed(0)
    frames = int(round(args.seconds * layout.fps))
    train_batch = random_batch(layout, args.batch, layout.frames, args.audio_dim)
    generation_batch = random_batch(layout, 1, frames, args.audio_dim, pose=False)

    lstm, head = nn.LSTM(args.audio_dim, 256, batch_first=True), nn.Linear(256, layout.pose)
    lstm_step = optimizer_step([*lstm.parameters(), *head.parameters()], lambda: nn.functional.mse_loss(
        head(lstm(train_batch["audio_features"])[0]), train_batch["pose"]))

    def lstm_generate() -> None:
        with torch.no_grad():
            head(lstm(generation_batch["audio_features"])[0])

    rows, notes = [], []
    for name in names:
        for size in ("cpu", "official"):
            torch.manual_seed(0)
            model = build(name, size, args.audio_dim)
            total = sum(p.numel() for p in model.parameters()) / 1e6
            trainable = sum(p.numel() for p in model.parameters() if p.requires_grad) / 1e6
            row = dict(system=name, size=size, total=total, trainable=trainable)
            if size == "official" and not args.official:
                rows.append(row)
                continue
            steps = system_steps(name, model, train_batch)
            step_times = interleaved({"lstm": lstm_step, **steps}, args.repeats)
            lstm_min, lstm_median = summary(step_times["lstm"])
            for key in steps:
                own_min, own_median = summary(step_times[key])
                rows.append((row if key == name else dict(system=key, size=size)) | dict(
                    step=(own_min, own_median), lstm=(lstm_min, lstm_median), ratio=own_min / lstm_min))
            main_row = next(r for r in reversed(rows) if r["system"] == name)
            model.eval()

            def generate() -> None:
                with torch.no_grad():
                    torch.manual_seed(1)
                    model.predict_step(generation_batch)

            gen_times = interleaved({"lstm": lstm_generate, name: generate}, args.repeats)
            gen_min, gen_median = summary(gen_times[name])
            main_row |= dict(gen=(gen_min, gen_median), rtf=gen_median / args.seconds,
                             gen_ratio=gen_min / min(gen_times["lstm"]), lstm_gen=min(gen_times["lstm"]))
            if note := generation_note(name, size, model, frames):
                notes.append(note)
            del model, steps
    return rows, notes, frames


def report(layout: Layout, rows: list[dict], notes: list[str], frames: int, args: argparse.Namespace) -> None:
    """One layout's table, its LSTM generation reference and the generation notes."""
    words = f", words < {layout.vocab}, speakers < {layout.speakers}" if layout.vocab is not None else ""
    print(f"{layout.name} layout: pose {layout.pose}, face {layout.face}{words}, audio_dim {args.audio_dim}; training "
          f"batch {args.batch} x {layout.frames} frames at {layout.fps} fps; generation 1 x {frames} frames "
          f"({args.seconds:g} s); torch threads {args.threads}, repeats {args.repeats} (+1 warm-up), seed 0; "
          "untrained models (random init)")
    print("times in s (min / median); step ratio and gen ratio = system min / LSTM(256) min, measured interleaved; "
          "RTF = median generation s / audio s")
    header = (f"{'system':18s} {'size':8s} {'params M':>9s} {'train M':>8s} {'step s min/med':>17s} "
              f"{'LSTM step min/med':>17s} {'ratio':>7s} {'gen s min/med':>17s} {'RTF':>8s} {'gen ratio':>9s}")
    print(header)
    print("-" * len(header))

    def pair(value: tuple[float, float] | None) -> str:
        return f"{value[0]:8.3f}/{value[1]:<8.3f}" if value else f"{'-':>17s}"

    for row in rows:
        params = (f"{row['total']:9.3f} {row['trainable']:8.3f}" if "total" in row else f"{'':9s} {'':8s}")
        ratio = f"{row['ratio']:7.1f}" if "ratio" in row else f"{'-':>7s}"
        rtf = f"{row['rtf']:8.4f}" if "rtf" in row else f"{'-':>8s}"
        gen_ratio = f"{row['gen_ratio']:9.1f}" if "gen_ratio" in row else f"{'-':>9s}"
        print(f"{row['system']:18s} {row['size']:8s} {params} {pair(row.get('step'))} {pair(row.get('lstm'))} "
              f"{ratio} {pair(row.get('gen'))} {rtf} {gen_ratio}")
    lstm_gens = [r["lstm_gen"] for r in rows if "lstm_gen" in r]
    if lstm_gens:
        print(f"LSTM(256) generation reference (forward on 1 x {frames}): min {min(lstm_gens):.4f} s")
    for note in notes:
        print(note)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--systems", default=",".join(CPU), help="comma-separated among " + ",".join(CPU))
    parser.add_argument("--batch", type=int, default=64,
                        help="training batch (x the layout's window: BEAT 34 frames, BEAT2 64)")
    parser.add_argument("--seconds", type=float, default=60.0, help="audio length generated in one batch of 1")
    parser.add_argument("--audio-dim", type=int, default=42, help="audio feature width (the recipes': 42)")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--official", action="store_true", help="also time the official sizes (slow)")
    args = parser.parse_args()
    names = args.systems.split(",")
    if unknown := sorted(set(names) - set(CPU)):
        parser.error(f"unknown systems {unknown}; choose among {','.join(CPU)}")
    warnings.filterwarnings("ignore")
    load_start = os.getloadavg()[0]
    torch.set_num_threads(args.threads)
    layouts = list(dict.fromkeys(LAYOUTS[name] for name in names))  # in the order of --systems
    results = [(layout, *measure(layout, [n for n in names if LAYOUTS[n] is layout], args)) for layout in layouts]
    load_end = os.getloadavg()[0]

    for layout, rows, notes, frames in results:
        report(layout, rows, notes, frames, args)
    if not args.official:
        print("official sizes counted only (no step, no generation); add --official to time them")
    print(f"load average (1 min): start {load_start:.2f}, end {load_end:.2f}")


if __name__ == "__main__":
    main()
