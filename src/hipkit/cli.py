"""The ``hipkit`` command: Lightning subcommands go to ``HipkitCLI``; the others are plain typed functions."""
from __future__ import annotations

import importlib
import sys
from collections.abc import Callable

LIGHTNING_COMMANDS = {
    "fit": "train a recipe (stages first, then the system, then test)",
    "validate": "run the validation loop of a recipe",
    "test": "test a recipe or a checkpoint and print the metrics",
    "predict": "run the prediction loop of a recipe",
}


def list_plugins() -> None:
    """Print every registered component by kind, with a one-line description."""
    from hipkit.registry import by_kind

    for kind, plugins in by_kind().items():
        print(f"{kind}:")
        width = max([len(p.name) for p in plugins] + [1])
        for plugin in plugins:
            origin = "" if plugin.source == "hipkit" else f"  [{plugin.source}]"
            print(f"  {plugin.name:<{width}}  {plugin.summary}{origin}")


# name -> (help, "module:function" or {subcommand: "module:function"}); imported only when run.
FUNCTION_COMMANDS: dict[str, tuple[str, str | dict[str, str]]] = {
    "data": ("data synth: write the embedded BEAT-format corpus; data prepare: build the preprocessing cache",
             {"synth": "hipkit.data.synth:synthesize", "prepare": "hipkit.data.prepare:prepare"}),
    "list": ("list registered components by kind", "hipkit.cli:list_plugins"),
    "ablate": ("train the variants of an ablation plan (hipkit ablate PLAN.yaml), write its results table",
               "hipkit.ablation.runner:ablate"),
    "evaluate": ("score a folder of generated motion against ground truth", "hipkit.evaluate:evaluate"),
    "generate": ("speech (+ transcript, speaker, emotion) -> BVH, face JSON, npz and MP4 with a trained model",
                 "hipkit.generate:generate"),
    "analyze": ("periodicity pictures of a motion file: Fig. 2 (Fourier bases) and Fig. 7 (PD phase manifold)",
                "hipkit.analyze:analyze"),
}


# Commands whose required arguments are positional (``hipkit ablate ablations/table5.yaml``).
POSITIONAL = {"ablate"}


def _load(target: str) -> Callable:
    module, function = target.split(":")
    return getattr(importlib.import_module(module), function)


def usage() -> str:
    lines = ["usage: hipkit COMMAND [options]   (hipkit COMMAND --help for a command's options)", "", "commands:"]
    helps = {**LIGHTNING_COMMANDS, **{name: text for name, (text, _) in FUNCTION_COMMANDS.items()}}
    for name, text in helps.items():
        lines.append(f"  {name:<9} {text}")
    lines += ["", "example: hipkit fit --config recipes/hip_full.yaml"]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    explicit = argv is not None
    argv = list(argv) if explicit else sys.argv[1:]
    if not argv or argv[0] in ("-h", "--help"):
        print(usage())
        return
    command = argv[0]
    if command in LIGHTNING_COMMANDS:
        from hipkit.lightning_cli import HipkitCLI

        HipkitCLI(args=argv if explicit else None)  # None: LightningCLI reads sys.argv itself
        return
    if command not in FUNCTION_COMMANDS:
        sys.exit(f"hipkit: unknown command {command!r}\n\n{usage()}")
    from jsonargparse import auto_cli

    target = FUNCTION_COMMANDS[command][1]
    function = {k: _load(v) for k, v in target.items()} if isinstance(target, dict) else _load(target)
    try:
        result = auto_cli({command: function}, args=argv, as_positional=command in POSITIONAL)
    except (ValueError, FileNotFoundError, FileExistsError) as error:
        sys.exit(f"hipkit {command}: {error}")
    if isinstance(result, dict):
        import json

        print(json.dumps(result, indent=2, default=str))
