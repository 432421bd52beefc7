"""Ray campaigns (local, 2 workers) equal the unsharded CLI runs; bad arguments fail first."""

from __future__ import annotations

import csv
import math

import pytest

from conftest import cli, cli_json
from gnc import campaign

ray = pytest.importorskip("ray")


def same(a, b) -> bool:
    return a == b or (isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b))


@pytest.fixture(scope="module")
def local_ray():
    ray.init(num_cpus=2, include_dashboard=False, logging_level="WARNING", log_to_driver=False)
    yield
    ray.shutdown()


def test_landing_campaign_equals_the_unsharded_cli_case_by_case(local_ray):
    rows = campaign.run("rocket-landing", 40, 17, shards=7, controller="mpc")
    ref = cli_json("eval", "--controller", "mpc", "--cases", "dispersed:40:17", "--no-replays")["cases"]
    assert len(rows) == len(ref) == 40
    for r, c in zip(rows, ref, strict=True):
        assert r.keys() == c.keys()
        for k in c:
            if k != "control_us_median":  # measured compute time
                assert r[k] == c[k], (c["case"], k)


def test_tether_campaign_equals_the_unsharded_cli_bit_for_bit(local_ray, tmp_path):
    frame = campaign.run("tether-retrieval", 4, 3, shards=2, as_frame=True)
    cli("run", "tether-retrieval", "--monte-carlo", "4", "--seed", "3", "--out", str(tmp_path))
    with open(tmp_path / "tether-retrieval" / "monte-carlo" / "runs.csv") as f:
        ref = list(csv.DictReader(f))
    assert list(frame["run"]) == [0, 1, 2, 3]
    for (_, r), c in zip(frame.iterrows(), ref, strict=True):
        for k, v in c.items():
            if k in ("run_failed", "ok"):
                want = v == "1"
            elif k in ("run", "seed", "failed_solves", "fallbacks"):
                want = int(v)
            else:
                want = float(v)  # Rust's shortest round-trip form: equal means the same bits
            assert same(r[k].item() if hasattr(r[k], "item") else r[k], want), (k, r[k], want)


@pytest.mark.parametrize(
    "args, kwargs, message",
    [
        (("rocket-launch", 4, 1), {}, "kind"),
        (("rocket-landing", 0, 1), {}, "runs"),
        (("rocket-landing", 4, -1), {}, "seed"),
        (("rocket-landing", 4, 1), {"controler": "mpc"}, "unknown option"),
        (("rocket-landing", 4, 1), {"controller": "bogus"}, "controller"),
        (("tether-retrieval", 4, 1), {"scenario": "rocket-hover"}, "only tether-retrieval"),
        (("rocket-landing", 4, 1), {"shards": 0}, "shards"),
    ],
)
def test_bad_arguments_raise_before_any_task(args, kwargs, message):
    was = ray.is_initialized()
    with pytest.raises(ValueError, match=message):
        campaign.run(*args, **kwargs)
    assert ray.is_initialized() == was
