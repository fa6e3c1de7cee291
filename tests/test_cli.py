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
