"""Train Stable-Baselines3 agents on ``gnc/RocketLander-v0`` for a few thousand steps.

Opt-in (torch is several GB, so it is not in the test requirements): in a venv of its own,

    pip install ./crates/gnc-py stable-baselines3
    python crates/gnc-py/examples/sb3_train.py --ppo-steps 20480 --sac-steps 3000

It trains PPO on 8 copies (``make_vec_env``) and SAC on one env, prints each one's steps per
second (learning included) and how many of the 24 thesis cases the trained policy lands by the
thesis verdict. A few thousand steps are far too few to learn to land; this checks that the
environment trains with SB3 without errors.
"""

from __future__ import annotations

import argparse
import time

import gymnasium
import numpy as np
import torch
from stable_baselines3 import PPO, SAC
from stable_baselines3.common.env_checker import check_env
from stable_baselines3.common.env_util import make_vec_env

import gnc  # noqa: F401  (registers gnc/RocketLander-v0)


def landed_on_thesis_cases(model) -> int:
    env = gnc.RocketLander()
    landed = 0
    for case in range(1, 25):
        obs, _ = env.reset(options={"case": case})
        while True:
            action, _ = model.predict(obs, deterministic=True)
            obs, _, term, trunc, info = env.step(action)
            if term or trunc:
                landed += bool(info["thesis_landed"])
                break
    return landed


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--ppo-steps", type=int, default=20480)
    p.add_argument("--sac-steps", type=int, default=3000)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--torch-threads", type=int, default=1, help="torch's intra-op threads (default 1: the "
                   "networks are small, and more threads only contend with the environments)")
    a = p.parse_args()
    torch.set_num_threads(a.torch_threads)
    check_env(gymnasium.make("gnc/RocketLander-v0").unwrapped)

    venv = make_vec_env("gnc/RocketLander-v0", n_envs=8, seed=a.seed)
    ppo = PPO("MlpPolicy", venv, n_steps=256, batch_size=256, seed=a.seed, verbose=0, device="cpu")
    t0 = time.perf_counter()
    ppo.learn(total_timesteps=a.ppo_steps)
    dt = time.perf_counter() - t0
    print(f"PPO: {ppo.num_timesteps} steps in {dt:.1f} s, {ppo.num_timesteps / dt:.0f} steps/s; "
          f"landed {landed_on_thesis_cases(ppo)}/24 thesis cases")

    sac = SAC("MlpPolicy", gymnasium.make("gnc/RocketLander-v0"), learning_starts=500, seed=a.seed, verbose=0, device="cpu")
    t0 = time.perf_counter()
    sac.learn(total_timesteps=a.sac_steps)
    dt = time.perf_counter() - t0
    print(f"SAC: {sac.num_timesteps} steps in {dt:.1f} s, {sac.num_timesteps / dt:.0f} steps/s; "
          f"landed {landed_on_thesis_cases(sac)}/24 thesis cases")
    assert np.isfinite(ppo.policy.parameters().__next__().detach().numpy()).all()


if __name__ == "__main__":
    main()
