"""gnc: guidance, navigation and control with a Rust core.

* :class:`RocketLander` — the rocket barge landing as a ``gymnasium.Env`` (registered as
  ``gnc/RocketLander-v0``), and :class:`RocketLanderVec`, its vector env stepped in Rust;
* :func:`solve_retrieval`, :func:`run_scenario`, :func:`eval_controller` — what ``gnc solve``,
  ``gnc run`` and ``gnc eval`` compute, as Python objects;
* :mod:`gnc.campaign` — Monte Carlo campaigns as Ray tasks, one deterministic shard each;
* ``python -m gnc.bench`` — steps per second from Python.
"""

from gymnasium.envs.registration import register, registry

from . import _gnc
from .api import eval_controller, run_scenario, solve_retrieval
from .envs import RocketLander, RocketLanderVec

__version__ = _gnc.__version__
__all__ = ["RocketLander", "RocketLanderVec", "eval_controller", "run_scenario", "solve_retrieval", "__version__"]

if "gnc/RocketLander-v0" not in registry:
    register(
        id="gnc/RocketLander-v0",
        entry_point="gnc.envs:RocketLander",
        vector_entry_point="gnc.envs:RocketLanderVec",
        max_episode_steps=None,
    )
