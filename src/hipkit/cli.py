"""The ``hipkit`` command: Lightning subcommands go to ``HipkitCLI``; the others are plain typed functions."""
from __future__ import annotations

import importlib
import sys
from collections.abc import Callable

from jsonargparse import ArgumentError

from hipkit.user_errors import USAGE_TIP, check_config_files, describe

# what a user's input can cause: printed as one or two lines, no traceback (unless --debug)
USER_ERRORS = (ValueError, FileNotFoundError, FileExistsError, ArgumentError)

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
    lines += ["", "--debug (anywhere): show the traceback of an error instead of its one-line message",
              "example: hipkit fit --config recipes/hip_full.yaml"]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    """Run ``hipkit COMMAND``. A user error (bad file, field or option) or Ctrl-C ends with one or two lines on
    stderr and exit code 1 (130 for Ctrl-C); ``--debug`` anywhere shows the traceback instead."""
    explicit = argv is not None
    argv = list(argv) if explicit else sys.argv[1:]
    debug = "--debug" in argv
    argv = [arg for arg in argv if arg != "--debug"]
    if not argv or argv[0] in ("-h", "--help"):
        print(usage())
        return
    command = argv[0]
    if command not in LIGHTNING_COMMANDS and command not in FUNCTION_COMMANDS:
        sys.exit(f"hipkit: unknown command {command!r}\n\n{usage()}")
    if not explicit:
        sys.argv[1:] = argv  # LightningCLI reads sys.argv itself (it warns when given both)
    try:
        _run(command, argv, explicit)
    except KeyboardInterrupt:
        if debug:
            raise
        print(f"hipkit {command}: interrupted", file=sys.stderr)
        sys.exit(130)
    except USER_ERRORS as error:
        if debug:
            raise
        message = describe(error)
        sys.exit(f"hipkit {command}: {message}" + ("" if "\n" in message else f"\n{USAGE_TIP}"))


def _run(command: str, argv: list[str], explicit: bool) -> None:
    check_config_files(argv)
    if command in LIGHTNING_COMMANDS:
        from hipkit.lightning_cli import HipkitCLI

        quiet = {"exit_on_error": False}  # parse errors raise, to be printed as one line by main
        HipkitCLI(args=argv if explicit else None, parser_kwargs={**quiet, **{c: quiet for c in LIGHTNING_COMMANDS}})
        return
    from jsonargparse import auto_cli

    target = FUNCTION_COMMANDS[command][1]
    function = {k: _load(v) for k, v in target.items()} if isinstance(target, dict) else _load(target)
    result = auto_cli({command: function}, args=argv, as_positional=command in POSITIONAL, exit_on_error=False)
    if isinstance(result, dict):
        import json

        print(json.dumps(result, indent=2, default=str))
