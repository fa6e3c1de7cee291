"""hipkit ablate in wandb, read back offline: every run grouped by plan with its job type and tags, and the summary
run's results table with the seeds' spread and p-values, and the claims' verdicts."""
import json
import math

import pytest

from hipkit.ablation.runner import ablate
from test_runner import TWO, toy_env, write_plan  # noqa: F401 (toy_env is a fixture)
from wandb_records import offline_runs


@pytest.mark.slow
def test_children_are_grouped_by_plan_and_the_summary_holds_the_table(tmp_path, toy_env, wandb_offline):  # noqa: F811
    runs = tmp_path / "runs"
    plan = write_plan(tmp_path, TWO.format(marker="x"))
    plan.write_text(plan.read_text() + "claims:\n  - {claim: more beats base, variant: more, against: base, "
                                       "metric: Score}\n")
    ablate(plan, seeds=2, runs=runs)
    by_type = {}
    for run in offline_runs(runs / "toy"):
        by_type.setdefault(run.run["job_type"], []).append(run)
    assert sorted((r.run["display_name"], r.run["run_group"], tuple(r.run["tags"])) for r in by_type["ablation"]) == [
        (f"toy/{variant}/seed{k}", "toy", ("toy", variant)) for variant in ("base", "more") for k in (0, 1)]
    (summary,) = by_type["ablation-summary"]
    assert (summary.run["display_name"], summary.run["run_group"]) == ("toy/results", "toy")
    (row,) = summary.rows_with("results")
    (table,) = summary.media(row["results"])
    table = json.loads(table.read_text())
    rows = {values[0]: dict(zip(table["columns"], values)) for values in table["data"]}
    assert rows["more"]["Score"] == 4.0 and math.isclose(rows["more"]["Score_std"], math.sqrt(0.5))
    assert rows["more"]["Score_test"] == "welch" and 0 < rows["more"]["Score_p"] < 1
    assert rows["more"]["Score_delta"] == 2.5  # (3.5 + 4.5) / 2 - (1 + 2) / 2, against the reference row
    (claims,) = summary.media(row["claims"])
    claims = json.loads(claims.read_text())
    (claim,) = [dict(zip(claims["columns"], values)) for values in claims["data"]]
    assert (claim["claim"], claim["delta"], claim["test"]) == ("more beats base", 2.5, "welch")
    assert claim["verdict"] == "not resolved" and claim["p"] == pytest.approx(0.07152, abs=1e-5)  # Welch, 2 vs 2 seeds
