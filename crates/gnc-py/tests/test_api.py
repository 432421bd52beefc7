"""solve / run / eval from Python equal the CLI's --json; shards; errors carry the CLI's messages."""

from __future__ import annotations

import json

import numpy as np
import pytest

import gnc
from conftest import cli, cli_json

MEASURED_EVAL = {"control_us_median", "control_us_p99"}


def strip_eval(report: dict) -> dict:
    r = json.loads(json.dumps(report))
    for c in r["cases"]:
        c.pop("control_us_median")
    for k in MEASURED_EVAL:
        r["summary"].pop(k)
    return r


def test_solve_retrieval_equals_the_cli(tmp_path):
    py = gnc.solve_retrieval(nodes=16, tf=8.0)
    ref = cli_json("solve", "retrieval", "--nodes", "16", "--tf", "8", "--out", str(tmp_path / "s"))
    for k in ref:
        if k not in ("solve_ms", "out"):
            assert py[k] == ref[k], k
    assert py["status"] == "converged" and py["out"] is None
    assert py["t"].shape == (17,) and py["x"].shape == (17, 4) and py["u"].shape == (17,)
    # The node table the CLI wrote holds the same trajectories, digit for digit.
    nodes = np.loadtxt(tmp_path / "s" / "nodes.csv", delimiter=",", skiprows=1)
    np.testing.assert_array_equal(nodes[:, 0], py["t"])
    np.testing.assert_array_equal(nodes[:, 1:5], py["x"])
    np.testing.assert_array_equal(nodes[:, 5], py["u"])


def test_solve_bad_input_raises_with_the_cli_message():
    with pytest.raises(ValueError) as e:
        gnc.solve_retrieval(nodes=1)
    p = cli("solve", "retrieval", "--nodes", "1", "--json", check=False)
    ref = json.loads(p.stdout)
    assert p.returncode == 2 and ref["status"] == "error" and str(e.value) == ref["error"]
    with pytest.raises(ValueError, match="form"):
        gnc.solve_retrieval(form="spectral")
    with pytest.raises(ValueError):
        gnc.solve_retrieval(tf=-1.0)


def test_eval_equals_the_cli():
    py = gnc.eval_controller("lqr", cases="dispersed:5:3")
    ref = cli_json("eval", "--controller", "lqr", "--cases", "dispersed:5:3", "--no-replays")
    assert strip_eval(py) == strip_eval(ref)
    assert py["case_set"] == "dispersed:5:3" and len(py["cases"]) == 5 and "shard" not in py


def test_eval_shards_partition_the_cases_and_merge_back():
    whole = gnc.eval_controller("pid", cases="dispersed:7:2")
    parts = [gnc.eval_controller("pid", cases="dispersed:7:2", shard=f"{i}/3") for i in range(3)]
    assert [len(p["cases"]) for p in parts] == [3, 2, 2]
    assert [c["case"] for c in parts[1]["cases"]] == [2, 5]
    assert parts[2]["shard"] == {"index": 2, "count": 3}
    merged = json.loads(gnc._gnc.merge_eval([json.dumps(p) for p in reversed(parts)]))
    assert strip_eval(merged) == strip_eval(whole)
    with pytest.raises(ValueError, match="missing"):
        gnc._gnc.merge_eval([json.dumps(p) for p in parts[:2]])
    with pytest.raises(ValueError, match="twice"):
        gnc._gnc.merge_eval([json.dumps(p) for p in (parts[0], parts[0], parts[1])])


@pytest.mark.parametrize(
    "kwargs, args",
    [
        ({"name": "bogus"}, ["--controller", "bogus"]),
        ({"cases": "dispersed:0"}, ["--cases", "dispersed:0"]),
        ({"preset": "moon"}, ["--preset", "moon"]),
        ({"shard": "3/3"}, ["--shard", "3/3"]),
    ],
)
def test_eval_bad_input_raises_with_the_cli_message(kwargs, args):
    with pytest.raises(ValueError) as e:
        gnc.eval_controller(**kwargs)
    p = cli("eval", *args, "--no-replays", check=False)
    assert p.returncode == 2 and p.stderr.strip() == f"error: {e.value}"


def test_run_scenario_equals_the_cli(tmp_path):
    py = gnc.run_scenario("rocket-freefall", out=tmp_path / "py")
    cli("run", "rocket-freefall", "--out", str(tmp_path / "cli"))
    ref = json.loads((tmp_path / "cli" / "rocket-freefall" / "summary.json").read_text())
    assert py == ref
    for f in ref["files"]:
        assert (tmp_path / "py" / "rocket-freefall" / f).read_bytes() == (tmp_path / "cli" / "rocket-freefall" / f).read_bytes(), f


def test_run_scenario_from_toml_text_and_seed(tmp_path):
    text = (gnc_repo_scenarios() / "cart-pendulum.toml").read_text()
    py = gnc.run_scenario(text, seed=4)
    cli("run", str(gnc_repo_scenarios() / "cart-pendulum.toml"), "--seed", "4", "--out", str(tmp_path))
    ref = json.loads((tmp_path / "cart-pendulum" / "summary.json").read_text())
    assert py == ref and py["seed"] == 4


def gnc_repo_scenarios():
    from conftest import REPO

    return REPO / "scenarios"


def test_run_scenario_bad_input_raises_with_the_cli_message(tmp_path):
    with pytest.raises(ValueError) as e:
        gnc.run_scenario("no-such-scenario")
    p = cli("run", "no-such-scenario", "--out", str(tmp_path), check=False)
    assert p.returncode == 2 and p.stderr.strip() == f"error: {e.value}"
    with pytest.raises(ValueError, match="<text>:"):
        gnc.run_scenario('name = "x"\n[cart-pendulum]\nt_end_s = -1.0\n')
