"""Parse many ``hipkit fit`` argument lists in one process, without training: ``--print_config`` of each.

``python -m hipkit.ablation.dry_parse REQUEST.json RESULT.json``: REQUEST is ``{name: [fit args...]}``; RESULT
gets ``{name: {"ok": bool, "config": printed YAML, "error": jsonargparse's message}}``. The ablation runner uses it
to check every variant of a plan before running any: the registry and parser are built once, not per variant.
A dry parse checks names, keys and types; errors raised by constructors (e.g. mismatched sizes) need a real run.
"""
from __future__ import annotations

import contextlib
import io
import json
import sys
from pathlib import Path


def dry_parse(args: list[str]) -> dict:
    """{"ok", "config", "error"} of ``hipkit fit <args> --print_config``."""
    from hipkit.lightning_cli import HipkitCLI

    out, err = io.StringIO(), io.StringIO()
    code: int | str | None = 0
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            HipkitCLI(args=["fit", *args, "--print_config"])
        except SystemExit as stop:
            code = stop.code
        except Exception as error:  # noqa: BLE001 - reported with the variant's name, not raised
            code, err = 1, io.StringIO(f"{type(error).__name__}: {error}")
    ok = code in (0, None)
    return {"ok": ok, "config": out.getvalue() if ok else "", "error": "" if ok else err.getvalue().strip()}


def main() -> None:
    request, result = Path(sys.argv[1]), Path(sys.argv[2])
    del sys.argv[1:]  # LightningCLI warns when args and sys.argv are both given
    from hipkit.atomic import atomic_write_text

    answers = {name: dry_parse(args) for name, args in json.loads(request.read_text()).items()}
    atomic_write_text(result, json.dumps(answers))


if __name__ == "__main__":
    main()
