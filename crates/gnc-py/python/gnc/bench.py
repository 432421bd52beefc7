"""``python -m gnc.bench [--json] [--seconds S]``: environment steps per second from Python.

* ``py.env_steps_per_s``: one :class:`gnc.RocketLander` (thesis preset, thesis observation),
  stepped from a Python loop through its Gymnasium ``step``, engine on (main 0.7, a swept
  nozzle), resetting when an episode ends (the reset cost is included).
* ``py.vec8_steps_per_s``: a :class:`gnc.RocketLanderVec` of 8 copies (threads = cores), the
  same actions, counting 8 steps per ``step`` call (autoresets included).

Each figure is the median over 5 timed windows of ``seconds / 5`` each, after a warm-up; the
JSON has the shape of ``gnc bench --json``: ``{name: {"name", "median", "unit", "p99"}}`` with
``p99`` the slowest window's rate.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time

import numpy as np

from .envs import RocketLander, RocketLanderVec

_WINDOWS = 5


def _actions(n: int | None) -> list[np.ndarray]:
    """64 prebuilt actions (so the loop times the environment, not the making of actions)."""
    out = []
    for k in range(64):
        a = np.array([0.7, 0.0, 0.2 * np.sin(0.1 * k)], dtype=np.float32)
        out.append(a if n is None else np.tile(a, (n, 1)))
    return out


def _rate(run_window, seconds: float) -> tuple[float, float]:
    run_window(min(0.2, seconds / _WINDOWS))  # warm-up
    rates = [run_window(seconds / _WINDOWS) for _ in range(_WINDOWS)]
    return statistics.median(rates), min(rates)


def single_env_rate(seconds: float = 2.0) -> tuple[float, float]:
    """(median, slowest) steps per second of one environment."""
    env = RocketLander(seed=0)
    env.reset(seed=0)
    acts = _actions(None)

    def window(dt: float) -> float:
        steps, t0 = 0, time.perf_counter()
        while True:
            for a in acts:
                _, _, term, trunc, _ = env.step(a)
                if term or trunc:
                    env.reset()
            steps += len(acts)
            t = time.perf_counter() - t0
            if t >= dt:
                return steps / t

    return _rate(window, seconds)


def vector_env_rate(num_envs: int = 8, seconds: float = 2.0, **kwargs) -> tuple[float, float]:
    """(median, slowest) steps per second of a vector env, all copies counted."""
    env = RocketLanderVec(num_envs, seed=0, **kwargs)
    env.reset(seed=0)
    acts = _actions(num_envs)

    def window(dt: float) -> float:
        calls, t0 = 0, time.perf_counter()
        while True:
            for a in acts:
                env.step(a)
            calls += len(acts)
            t = time.perf_counter() - t0
            if t >= dt:
                return calls * num_envs / t

    try:
        return _rate(window, seconds)
    finally:
        env.close()


def figures(seconds: float = 2.0) -> dict[str, dict]:
    """The figures, as ``gnc bench --json`` shapes them."""
    out = {}
    for name, (median, low) in (
        ("py.env_steps_per_s", single_env_rate(seconds)),
        ("py.vec8_steps_per_s", vector_env_rate(8, seconds)),
    ):
        out[name] = {"name": name, "median": median, "unit": "steps/s", "p99": low}
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m gnc.bench", description=__doc__.split("\n\n")[0])
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--seconds", type=float, default=2.0, help="timed seconds per figure (default 2)")
    a = p.parse_args(argv)
    if not a.seconds > 0:
        p.error("--seconds must be > 0")
    figs = figures(a.seconds)
    if a.json:
        print(json.dumps(figs))
    else:
        print(f"{os.cpu_count()} cores")
        for f in figs.values():
            print(f"{f['name']:<28} {f['median']:>12.0f} {f['unit']}  (slowest window {f['p99']:.0f})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
