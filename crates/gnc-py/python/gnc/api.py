"""What ``gnc solve``, ``gnc run`` and ``gnc eval`` compute, as Python objects.

Each function calls the code the ``gnc`` binary runs and returns the object its ``--json``
prints (for ``gnc run``: the run's ``summary.json``), parsed. Bad input raises ``ValueError``
with the CLI's message; a run that fails raises ``RuntimeError``.
"""

from __future__ import annotations

import json
import os
from typing import Any

from . import _gnc


def _path(p: str | os.PathLike | None) -> str | None:
    return None if p is None else os.fspath(p)


def solve_retrieval(
    nodes: int = 32,
    tf: float = 10.0,
    form: str = "integral",
    umax: float | None = None,
    problem: str = "retrieval",
    out: str | os.PathLike | None = None,
) -> dict[str, Any]:
    """One LGL pseudospectral solve of the tether length transfer (``gnc solve PROBLEM --json``).

    Returns the CLI's object (``status``, ``cost``, ``iterations``, ``kkt``, ``solve_ms``, …) with
    the node trajectories added as numpy arrays: ``t`` (τ, N+1), ``x`` (N+1 × 4: θ, θ′, Λ, Λ′)
    and ``u`` (tension, N+1). A solve that does not converge is a result (its ``status`` says so),
    not an exception. ``nodes.csv``/``dense.csv`` are written to ``out`` only when it is given.
    """
    text, t, x, u = _gnc.solve(problem, nodes, float(tf), form, umax, _path(out))
    result = json.loads(text)
    result.update(t=t, x=x, u=u)
    return result


def run_scenario(source: str | os.PathLike, seed: int | None = None, out: str | os.PathLike | None = None) -> dict[str, Any]:
    """Run a scenario (``gnc run SCENARIO``): a file path, a built-in name or TOML text.

    Returns its ``summary.json`` object; with ``out`` the results folder ``out/<name>/`` is
    written as the CLI writes it.
    """
    return json.loads(_gnc.run_scenario(os.fspath(source), seed, _path(out)))


def eval_controller(
    name: str = "mpc",
    cases: str = "thesis",
    preset: str = "thesis",
    deck: str = "committed",
    policy: str | os.PathLike | None = None,
    design: str | os.PathLike | None = None,
    shard: str | None = None,
    out: str | os.PathLike | None = None,
) -> dict[str, Any]:
    """Evaluate a landing controller (``gnc eval --controller NAME --cases CASES --json``).

    ``cases`` is ``"thesis"`` or ``"dispersed:N[:SEED]"``; ``shard="i/n"`` runs only the cases at
    positions k with k mod n = i. With ``out`` the replays and ``eval.json`` are written as the
    CLI writes them. The per-step compute times (``control_us_*``) are measured, so they vary
    between runs; every other field depends on the arguments only.
    """
    return json.loads(_gnc.eval_controller(name, cases, preset, deck, _path(policy), _path(design), shard, _path(out)))
