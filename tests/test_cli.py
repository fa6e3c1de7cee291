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


def fails(argv: list[str], capsys) -> str:
    """The message of a command that must fail as a user error: exit code 1, at most 3 lines, no traceback."""
    with pytest.raises(SystemExit) as stop:
        main(argv)
    message = str(stop.value)
    assert isinstance(stop.value.code, str), stop.value.code  # sys.exit(message): exit code 1
    assert len(message.splitlines()) <= 2 and "Traceback" not in message, message
    assert "usage:" not in capsys.readouterr().err
    return message


def toy_recipe(tmp_path, text: str) -> str:
    path = tmp_path / "recipe.yaml"
    path.write_text(text)
    return str(path)


def test_recipe_errors_are_one_line_naming_the_file_and_key(tmp_path, capsys):
    message = fails(["fit", "--config", toy_recipe(tmp_path, "model:\n  class_path: HIPP\n")], capsys)
    assert message.startswith("hipkit fit: class_path of model: unknown systems 'HIPP'. Valid names (closest first): "
                              "HIP, "), message
    nested = "model:\n  class_path: HIP\n  init_args:\n    body:\n      class_path: BodyDecodr\n"
    message = fails(["fit", "--config", toy_recipe(tmp_path, nested)], capsys)
    assert "class_path of model.init_args.body: unknown component 'BodyDecodr'. Valid names (closest first): " \
           "BodyDecoder, " in message, message
    value = nested.replace("BodyDecodr", "BodyDecoder\n      init_args: {hidden: abc}")
    message = fails(["fit", "--config", toy_recipe(tmp_path, value)], capsys)
    assert "hipkit fit: model.init_args.body.init_args.hidden: Expected a <class 'int'>. Got value: abc" in message
    message = fails(["fit", "--config", toy_recipe(tmp_path, "trainer:\n  max_epochs: 2\n  max_epoch: 3\n")], capsys)
    assert message.startswith("hipkit fit: ") and "max_epoch" in message
    broken = "trainer:\n  max_epochs: 2\nmodel:\n  class_path: HIP\n   init_args: {}\n"
    message = fails(["fit", "--config", toy_recipe(tmp_path, broken)], capsys)
    assert message.startswith(f"hipkit fit: {tmp_path / 'recipe.yaml'}, line 5, column 13: YAML syntax error"), message
    assert "hipkit fit: nope.yaml: config file not found" in fails(["fit", "--config", "nope.yaml"], capsys)


def test_debug_shows_the_traceback(tmp_path):
    with pytest.raises(ValueError, match="config file not found"):
        main(["fit", "--config", str(tmp_path / "nope.yaml"), "--debug"])


def test_fit_on_a_corpus_with_a_bad_file_is_one_line_and_leaves_no_run_folder(tmp_path, capsys):
    import os
    from pathlib import Path

    from shrink import tiny_args

    from hipkit.data.synth import synthesize

    corpus = synthesize(tmp_path / "corpus", minutes=0.3, progress=False)
    bad = sorted(corpus.glob("2/*.json"))[0]
    bad.write_text("{not json")
    recipe = Path(__file__).parents[1] / "recipes" / "hip_full.yaml"
    message = fails(["fit", "--config", str(recipe), *tiny_args(tmp_path), "--run_name", "bad",
                     "--data.init_args.synthesize_if_missing", "false"], capsys)
    assert message.startswith("hipkit fit: ") and str(bad) in message
    assert not (Path(os.environ["HIPKIT_RUNS"]) / "bad").exists()
