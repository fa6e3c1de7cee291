"""The hipkit command line dispatcher."""
import pytest

from hipkit.cli import FUNCTION_COMMANDS, LIGHTNING_COMMANDS, main


def test_help_lists_every_command(capsys):
    main(["--help"])
    out = capsys.readouterr().out
    for command in [*LIGHTNING_COMMANDS, *FUNCTION_COMMANDS]:
        assert f"  {command} " in out


def test_unknown_command_fails_with_usage():
    with pytest.raises(SystemExit) as error:
        main(["fly"])
    assert "unknown command 'fly'" in str(error.value) and "hipkit fit --config" in str(error.value)


def test_list_groups_builtin_components(capsys):
    main(["list"])
    out = capsys.readouterr().out
    kinds = [line[:-1] for line in out.splitlines() if line and not line.startswith(" ")]
    assert kinds == ["data modules", "audio encoders", "systems", "components", "metrics"]


def test_function_results_with_paths_print_as_json(capsys, monkeypatch, tmp_path):
    import json
    import types

    from hipkit import cli

    def fake(out: str = "x") -> dict:
        """A command returning paths, as generate and analyze do."""
        return {"bvh": tmp_path / out}

    monkeypatch.setitem(cli.FUNCTION_COMMANDS, "fake", ("a fake command", "fake_module:fake"))
    monkeypatch.setitem(__import__("sys").modules, "fake_module", types.SimpleNamespace(fake=fake))
    main(["fake", "--out", "y.bvh"])
    assert json.loads(capsys.readouterr().out) == {"bvh": str(tmp_path / "y.bvh")}
