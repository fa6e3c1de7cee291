"""The plans in ablations/ carry the paper's numbers, name the command that runs them, and the variant override files
name real HIP arguments."""
import functools
import inspect
import shlex
import types
import typing
from pathlib import Path

import pytest
import yaml

from hipkit import cli
from hipkit.ablation import runner
from hipkit.ablation.plan import load_plan
from hipkit.ablation.table import collect

ROOT = Path(__file__).resolve().parents[2]

# The paper's Δ columns (Tab. 4, Tab. 5), typed from the paper, not computed.
PAPER_DELTAS = {
    "table4": {"camn_pd": -7.0},
    "table5": {"no_pd": -22.1, "no_face": -29.9, "no_np": -22.8, "n2": -39.6, "n5": -46.8, "full": -48.4},
}


HIPKIT_MEASURES = {"SpeechMotionCorr"}


def test_every_plan_loads():
    names = sorted(p.stem for p in (ROOT / "ablations").glob("*.yaml"))
    assert names == ["table1", "table2", "table3", "table4", "table5"]
    for name in names:
        plan = load_plan(ROOT / "ablations" / f"{name}.yaml", check_files=False)
        assert plan.name == name
        official = {m.name for m in plan.metrics} - HIPKIT_MEASURES  # the paper has no value of hipkit's own
        assert all(set(v.paper) == official for v in plan.variants), name


def test_each_plan_header_gives_a_command_that_runs_it(monkeypatch):
    calls = []

    @functools.wraps(runner.ablate)
    def record(plan, **kwargs):
        calls.append(Path(plan))

    monkeypatch.setattr(runner, "ablate", record)
    monkeypatch.chdir(ROOT)
    for path in sorted((ROOT / "ablations").glob("*.yaml")):
        (line,) = [line for line in path.read_text().splitlines() if line.startswith("# Run: ")]
        argv = shlex.split(line.removeprefix("# Run: ").split("  (")[0])
        assert argv[:2] == ["hipkit", "ablate"], path.name
        cli.main(argv[1:])
        assert calls[-1].resolve() == path, path.name


@pytest.mark.parametrize("name", sorted(PAPER_DELTAS))
def test_paper_deltas_match_the_paper(name):
    plan = load_plan(ROOT / "ablations" / f"{name}.yaml", check_files=False)
    rows = collect(plan, {v.name: [] for v in plan.variants}, failures={})
    deltas = {row.variant: round(row.cells["FGD"].paper_delta, 6) for row in rows if row.variant != plan.reference}
    assert deltas == PAPER_DELTAS[name]


def test_variant_override_files_exist():
    plan = load_plan(ROOT / "ablations" / "table5.yaml", check_files=False)
    configs = {path for variant in plan.variants for path in variant.configs}
    assert configs and all(path.is_file() for path in configs)


def _component_class(annotation) -> type:
    """``FaceGenerator | None`` -> FaceGenerator."""
    if isinstance(annotation, types.UnionType) or typing.get_origin(annotation) is typing.Union:
        (annotation,) = [a for a in typing.get_args(annotation) if a is not type(None)]
    return annotation


def _check_init_args(cls: type, init_args: dict, where: str) -> None:
    hints = typing.get_type_hints(cls.__init__)
    parameters = inspect.signature(cls.__init__).parameters
    for key, value in init_args.items():
        assert key in parameters, f"{where}: {cls.__name__} has no argument {key!r}"
        if isinstance(value, dict) and "init_args" in value:
            _check_init_args(_component_class(hints[key]), value["init_args"], f"{where}.{key}")


@pytest.mark.parametrize("path", sorted((ROOT / "recipes" / "variants").glob("*.yaml")), ids=lambda p: p.name)
def test_variant_overrides_name_hip_arguments(path):
    from hipkit.systems.hip import HIP

    override = yaml.safe_load(path.read_text())
    assert set(override) == {"model"} and set(override["model"]) == {"init_args"}
    _check_init_args(HIP, override["model"]["init_args"], path.name)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["table1", "table2", "table3", "table4", "table5"])
def test_plan_variants_parse_against_the_recipes(name, tmp_path):
    """Every variant dry-parses (``hipkit fit --print_config``); skipped until the plan's recipes exist."""
    from hipkit.ablation.runner import check_variants

    plan = load_plan(ROOT / "ablations" / f"{name}.yaml", check_files=False)
    missing = sorted({str(p.relative_to(ROOT)) for v in plan.built for p in (*plan.base, *v.configs)
                      if not p.is_file()})
    if missing:
        pytest.skip(f"{name}: recipes not written yet: {', '.join(missing)}")
    configs = check_variants(plan, plan.built, tmp_path / "runs")
    assert set(configs) == {v.name for v in plan.built}
