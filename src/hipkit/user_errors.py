"""What a user sees when a ``hipkit`` command fails: one or two lines naming the file and field, no traceback.

- ``check_config_files(argv)``: every ``--config`` / ``-c`` file given must be valid YAML (safe loader); a syntax
  error names the file, line and column (jsonargparse would say ``"<unicode string>", line 9``).
- ``describe(error)``: an exception as the user reads it. A nested jsonargparse error becomes its innermost problem
  with the full dotted key (``model.init_args.body.init_args.hidden: Expected a <class 'int'>. Got value: abc``);
  a ``class_path`` that names no registered class becomes the registry's list of valid names of that kind, closest
  first (``hipkit.registry.unknown_name``).
"""
from __future__ import annotations

import re
from pathlib import Path

import yaml

USAGE_TIP = "(hipkit COMMAND --help lists the options; --debug shows the traceback)"


def config_files(argv: list[str]) -> list[Path]:
    """The files given as ``--config F``, ``--config=F`` or ``-c F``."""
    files = []
    for flag, value in zip(argv, argv[1:] + [""]):
        if flag in ("--config", "-c") and value:
            files.append(Path(value))
        elif flag.startswith("--config="):
            files.append(Path(flag.split("=", 1)[1]))
    return files


def check_config_files(argv: list[str]) -> None:
    """Raise ValueError naming file, line and column for a ``--config`` file that is not valid YAML."""
    for path in config_files(argv):
        if not path.is_file():
            raise ValueError(f"{path}: config file not found")
        try:
            yaml.safe_load(path.read_text(encoding="utf-8"))
        except UnicodeDecodeError as error:
            raise ValueError(f"{path}: not a UTF-8 text file ({error.reason})") from None
        except yaml.MarkedYAMLError as error:
            mark = error.problem_mark or error.context_mark
            where = f", line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
            raise ValueError(f"{path}{where}: YAML syntax error: {error.problem or error.context}") from None
        except yaml.YAMLError as error:
            raise ValueError(f"{path}: YAML error: {error}") from None


_PARSER_KEY = re.compile(r'Parser key "([^"]+)":')
_NESTING = re.compile(r"Does not validate against|Subtypes:|Errors:|Given value|Problem with given class_path")
_KINDS = {"model": "systems", "data": "data modules", "audio_encoder": "audio encoders"}  # by the key's last part


def innermost(text: str) -> tuple[str, str]:
    """(dotted config key, message) of the first innermost problem of a nested jsonargparse error."""
    keys = []
    for line in (raw.strip(" -") for raw in text.splitlines()):
        if (key := _PARSER_KEY.fullmatch(line)) is not None:
            keys.append(key[1])
        elif line and not _NESTING.match(line):
            return ".init_args.".join(keys), line
    return ".init_args.".join(keys), text.strip().splitlines()[0] if text.strip() else ""


def describe(error: BaseException) -> str:
    """The one- or two-line text of ``error`` for the user."""
    from hipkit.registry import unknown_name

    key, message = innermost(str(error))
    bare = re.fullmatch(r"Expected a dot import path string: (\w+)", message)
    if bare is not None:
        return unknown_name(bare[1], _KINDS.get(key.split(".")[-1]), where=f"class_path of {key or 'the recipe'}")
    return f"{key}: {message}" if key else message or type(error).__name__
