"""Shrink a real recipe for tests: a tiny embedded corpus, a few steps, one-epoch stages."""
from pathlib import Path

TINY_STAGES = "{fgd: {max_epochs: 1}, pd: {max_epochs: 1}, face: {max_epochs: 1}}"


def tiny_args(tmp: Path, steps: int = 2) -> list[str]:
    """Dotted overrides that make any hipkit recipe run in seconds on a 2.5-minute corpus (12 takes of 12.5 s: BeatAlign starts at 10 s) under ``tmp``."""
    return [
        "--data.init_args.root", str(tmp / "corpus"), "--data.init_args.cache_dir", str(tmp / "cache"),
        "--data.init_args.synth_minutes", "2.5", "--data.init_args.batch_size", "8",
        "--trainer.max_steps", str(steps), "--trainer.enable_progress_bar", "false",
        "--trainer.num_sanity_val_steps", "0", "--stages", TINY_STAGES,
    ]
