"""Monte Carlo campaigns as Ray tasks, one deterministic shard each.

``run(kind, runs, seed, address=None, **options)`` splits a campaign into ``shards`` tasks; task
i runs the runs (or cases) k with k mod shards = i in the Rust core, exactly what
``--shard i/shards`` runs on the command line, and the driver merges the shards with the code
of ``gnc merge``. The result does not depend on the number of shards or workers: it is the
unsharded CLI run's, case by case.

Kinds:

* ``"rocket-landing"``: the dispersed landings of ``gnc eval --cases dispersed:RUNS:SEED``;
  options ``controller`` (default ``"mpc"``), ``preset``, ``deck``, ``policy``, ``design``. Rows:
  the per-case objects of ``gnc eval --json`` (``case``, ``thesis_verdict``, ``strict_landed``,
  ``touchdown_vz``, ``fuel``, ``final_cost``, …).
* ``"tether-retrieval"``: the Monte Carlo of ``gnc run tether-retrieval --monte-carlo RUNS``;
  option ``scenario`` (a tether-retrieval scenario file or built-in name, default
  ``"tether-retrieval"``). Rows: the columns of its ``runs.csv``.

``address=None`` starts a local Ray with ``workers`` CPUs (default: all) and stops it after;
``address="auto"`` or ``"ray://host:10001"`` joins a running cluster (every node needs the
``gnc`` package installed). Without Ray, the same campaign is a job array of
``gnc eval --cases dispersed:RUNS:SEED --shard $i/$n --json > shard-$i.json`` (or
``gnc run SCENARIO --monte-carlo RUNS --shard $i/$n``) followed by ``gnc merge`` of the shard
files or folders; see the README.
"""

from __future__ import annotations

import csv
import io
import json
import os
from typing import Any

from . import _gnc

KINDS = ("rocket-landing", "tether-retrieval")
_OPTIONS = {
    "rocket-landing": {"controller": "mpc", "preset": "thesis", "deck": "committed", "policy": None, "design": None},
    "tether-retrieval": {"scenario": "tether-retrieval"},
}
_INT_COLUMNS = {"run", "seed", "failed_solves", "fallbacks"}
_BOOL_COLUMNS = {"run_failed", "ok"}


def landing_shard(runs: int, seed: int, index: int, count: int, options: dict[str, Any], dry_run: bool = False) -> str:
    """One shard of a dispersed-landing campaign: its ``gnc eval --json`` report text."""
    o = options
    policy = None if o["policy"] is None else os.fspath(o["policy"])
    design = None if o["design"] is None else os.fspath(o["design"])
    return _gnc.eval_controller(o["controller"], f"dispersed:{runs}:{seed}", o["preset"], o["deck"], policy, design, f"{index}/{count}", None, dry_run)


def tether_shard(runs: int, seed: int, index: int, count: int, options: dict[str, Any], dry_run: bool = False) -> str:
    """One shard of a tether-retrieval Monte Carlo: its ``runs.csv`` text."""
    return _gnc.monte_carlo_shard(os.fspath(options["scenario"]), runs, seed, f"{index}/{count}", dry_run)


def _csv_rows(text: str) -> list[dict[str, Any]]:
    rows = []
    for r in csv.DictReader(io.StringIO(text)):
        row: dict[str, Any] = {}
        for k, v in r.items():
            if k in _INT_COLUMNS:
                row[k] = int(v)
            elif k in _BOOL_COLUMNS:
                row[k] = v == "1"
            else:
                row[k] = float(v)
        rows.append(row)
    return rows


def merge(kind: str, runs: int, texts: list[str]) -> list[dict[str, Any]]:
    """Merge the shards' outputs (as ``gnc merge`` does) into rows in run order."""
    if kind == "rocket-landing":
        return json.loads(_gnc.merge_eval(texts))["cases"]
    return _csv_rows(_gnc.merge_monte_carlo(texts, runs))


def _check(kind: str, runs: int, seed: int, shards: int | None, options: dict[str, Any]) -> dict[str, Any]:
    if kind not in KINDS:
        raise ValueError(f"kind = {kind!r}: expected one of {', '.join(KINDS)}")
    if not isinstance(runs, int) or isinstance(runs, bool) or runs < 1:
        raise ValueError(f"runs = {runs!r}: expected an integer >= 1")
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise ValueError(f"seed = {seed!r}: expected an integer >= 0")
    if shards is not None and (not isinstance(shards, int) or shards < 1):
        raise ValueError(f"shards = {shards!r}: expected an integer >= 1")
    unknown = sorted(set(options) - set(_OPTIONS[kind]))
    if unknown:
        raise ValueError(f"{kind}: unknown option(s) {', '.join(unknown)} (accepted: {', '.join(_OPTIONS[kind])})")
    return {**_OPTIONS[kind], **options}


def run(
    kind: str,
    runs: int,
    seed: int,
    address: str | None = None,
    *,
    shards: int | None = None,
    workers: int | None = None,
    as_frame: bool = False,
    **options: Any,
):
    """Run a campaign as Ray tasks and return one table: a list of dicts in run order, or a
    pandas DataFrame with ``as_frame=True``.

    ``shards`` defaults to the cluster's CPU count (at most ``runs``); ``workers`` is the CPU
    count of a local Ray (``address=None``, default all cores). Arguments and options are checked
    before any task starts.
    """
    opts = _check(kind, runs, seed, shards, options)
    # Check everything once here, so a bad option fails now with the CLI's message.
    (landing_shard if kind == "rocket-landing" else tether_shard)(runs, seed, 0, 1, opts, dry_run=True)
    import ray

    started = False
    if not ray.is_initialized():
        if address is None:
            ray.init(num_cpus=workers or os.cpu_count(), include_dashboard=False, logging_level="WARNING", log_to_driver=False)
        else:
            ray.init(address=address, logging_level="WARNING")
        started = True
    try:
        n = shards or max(1, int(ray.cluster_resources().get("CPU", 1)))
        n = min(n, runs)
        task = ray.remote(num_cpus=1)(landing_shard if kind == "rocket-landing" else tether_shard)
        texts = ray.get([task.remote(runs, seed, i, n, opts) for i in range(n)])
    finally:
        if started:
            ray.shutdown()
    rows = merge(kind, runs, texts)
    if as_frame:
        import pandas

        return pandas.DataFrame(rows)
    return rows
