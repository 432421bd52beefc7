"""The rocket-landing environments as Gymnasium classes, on the Rust cores of ``gnc._gnc``."""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import _gnc

_INFO_KEYS = (
    "end",
    "thesis_landed",
    "strict_landed",
    "final_cost",
    "fuel_used_kg",
    "touchdown_vx",
    "touchdown_vz",
    "episode_steps",
    "final_state",
)


def _box(bounds: tuple[list[float], list[float]]) -> spaces.Box:
    low, high = bounds
    return spaces.Box(np.array(low, dtype=np.float32), np.array(high, dtype=np.float32), dtype=np.float32)


class RocketLander(gymnasium.Env):
    """The 2D rocket barge landing (rapier2d at 60 Hz, the thesis's vehicle) as a Gymnasium env.

    Actions are ``[main in [0, 1], side in [-1, 1], nozzle in rad (±15°)]``. The observation is the
    thesis's normalised 8-vector (``observation="thesis"``) or ``[x, z, vx, vz, theta, omega,
    left leg, right leg, fuel kg, mass kg]`` relative to the deck centre (``"full"``).

    Each reset starts benchmark case ``case`` (1..24) when given, else the next start of the
    seed's training stream (drawn over the thesis envelope, never an evaluation case).
    ``reset(options={"case": k})`` or ``{"initial": [x/W, z/H, vx, vz, theta, omega]}`` choose one
    start. A reset without a seed continues the stream; the first uses ``seed`` (default 0).

    Episodes end by the thesis's rules (``terminated``) or after ``max_steps`` steps
    (``truncated``); the step info then holds the verdicts, touchdown speeds, fuel used, final
    cost and state. ``render_mode="rgb_array"`` draws ``render_size`` frames in Rust.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 60}

    def __init__(
        self,
        preset: str = "thesis",
        case: int | None = None,
        seed: int | None = None,
        render_mode: str | None = None,
        observation: str = "thesis",
        deck: str = "committed",
        max_steps: int = 1000,
        render_size: tuple[int, int] = (600, 400),
    ):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode = {render_mode!r}: expected None or 'rgb_array'")
        self._core = _gnc.LanderCore(preset, observation, deck, case, max_steps, 0 if seed is None else seed)
        self.action_space = _box(self._core.action_bounds())
        self.observation_space = _box(self._core.observation_bounds())
        self.render_mode = render_mode
        self.render_size = (int(render_size[0]), int(render_size[1]))
        self.spec_args = {"preset": preset, "observation": observation, "deck": deck, "case": case, "max_steps": max_steps}

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        return self._core.reset(seed, options), {}

    def step(self, action):
        return self._core.step(action)

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        return self._core.render(*self.render_size)


class RocketLanderVec(VectorEnv):
    """``num_envs`` copies of :class:`RocketLander` stepped together in Rust, the GIL released.

    Copy i behaves exactly as ``RocketLander(..., seed=seed + i)``; ``reset(seed=s)`` seeds copy
    i with ``s + i`` as Gymnasium's ``SyncVectorEnv`` does. Autoreset is Gymnasium's next-step
    mode: a copy whose episode ended is reset by the following ``step`` (its action ignored,
    reward 0). The info holds the end-of-episode fields of the copies that ended in that step,
    as arrays with ``_name`` masks.

    ``threads`` (default: the cores) step the copies; a worker spins ``spin_us`` µs for the next
    step before it sleeps, which saves the wake-up of a sleeping thread on every step. With
    other busy processes on the same cores (e.g. a learner's own threads) use ``spin_us=0``.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs: int,
        preset: str = "thesis",
        case: int | None = None,
        seed: int | None = None,
        observation: str = "thesis",
        deck: str = "committed",
        max_steps: int = 1000,
        threads: int | None = None,
        spin_us: float = 20.0,
        render_mode: str | None = None,
    ):
        if render_mode is not None:
            raise ValueError("RocketLanderVec does not render; use RocketLander(render_mode='rgb_array')")
        self._core = _gnc.VecCore(num_envs, preset, observation, deck, case, max_steps, 0 if seed is None else seed, threads, spin_us)
        self.num_envs = num_envs
        one = _gnc.LanderCore(preset, observation, deck, case, max_steps, 0)
        self.single_action_space = _box(one.action_bounds())
        self.single_observation_space = _box(one.observation_bounds())
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.render_mode = None

    @property
    def threads(self) -> int:
        """Threads stepping the copies."""
        return self._core.threads

    def reset(self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None):
        if seed is not None:
            self._np_random, self._np_random_seed = gymnasium.utils.seeding.np_random(seed if isinstance(seed, int) else seed[0])
        return self._core.reset(seed, options), {}

    def step(self, actions):
        if not isinstance(actions, np.ndarray):
            actions = np.asarray(actions, dtype=np.float64)
        obs, rewards, terminated, truncated, ended = self._core.step(actions)
        return obs, rewards, terminated, truncated, (_vector_info(ended, self.num_envs) if ended else {})


def _vector_info(ended: list[tuple[int, dict]], n: int) -> dict[str, np.ndarray]:
    """Gymnasium's vector info layout: one array per key, and a ``_key`` mask of the copies set."""
    info: dict[str, np.ndarray] = {}
    mask = np.zeros(n, dtype=bool)
    for i, _ in ended:
        mask[i] = True
    for key in _INFO_KEYS:
        first = ended[0][1][key]
        if isinstance(first, bool):
            arr = np.zeros(n, dtype=bool)
        elif isinstance(first, int):
            arr = np.zeros(n, dtype=np.int64)
        elif isinstance(first, float):
            arr = np.zeros(n, dtype=np.float64)
        else:
            arr = np.full(n, None, dtype=object)
        for i, d in ended:
            arr[i] = d[key]
        info[key] = arr
        info["_" + key] = mask.copy()
    return info
