"""The Gymnasium environments: checks, determinism, vector semantics, rendering, bad input."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import gnc


def test_check_env_passes():
    check_env(gnc.RocketLander(), skip_render_check=True)
    check_env(gnc.RocketLander(observation="full", preset="physical"), skip_render_check=True)


def test_check_env_passes_with_rendering():
    env = gnc.RocketLander(render_mode="rgb_array", render_size=(160, 100))
    check_env(env)
    env.reset(seed=3)
    frame = env.render()
    assert frame.shape == (100, 160, 3) and frame.dtype == np.uint8
    # Sky, sea and the vehicle: not one flat colour.
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 4


def test_spaces_are_float32_boxes():
    env = gnc.RocketLander()
    for space in (env.action_space, env.observation_space):
        assert isinstance(space, gymnasium.spaces.Box) and space.dtype == np.float32
    assert env.action_space.shape == (3,) and env.observation_space.shape == (8,)
    assert gnc.RocketLander(observation="full").observation_space.shape == (10,)
    obs, info = env.reset(seed=0)
    assert obs.dtype == np.float32 and obs in env.observation_space and info == {}


def test_registered_with_gymnasium():
    env = gymnasium.make("gnc/RocketLander-v0")
    obs, _ = env.reset(seed=1)
    assert obs.shape == (8,)
    venv = gymnasium.make_vec("gnc/RocketLander-v0", num_envs=3, vectorization_mode="vector_entry_point")
    assert isinstance(venv.unwrapped, gnc.RocketLanderVec)
    assert venv.reset(seed=1)[0].shape == (3, 8)


def rollout(env, seed, steps, action_seed=0):
    rng = np.random.default_rng(action_seed)
    out = [env.reset(seed=seed)[0]]
    for _ in range(steps):
        a = rng.uniform(env.action_space.low, env.action_space.high).astype(np.float32)
        obs, r, term, trunc, info = env.step(a)
        out.append(np.concatenate([obs, [r, term, trunc]]))
        if term or trunc:
            out.append(env.reset()[0])
    return out


def test_same_seed_same_episode_and_unseeded_resets_continue_the_stream():
    a = rollout(gnc.RocketLander(max_steps=150), 5, 500)
    b = rollout(gnc.RocketLander(max_steps=150), 5, 500)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    c = rollout(gnc.RocketLander(max_steps=150), 6, 500)
    assert not np.array_equal(a[0], c[0])
    # Successive unseeded resets draw new starts; the construction seed sets the first.
    env = gnc.RocketLander(seed=9)
    starts = [env.reset()[0] for _ in range(3)]
    assert not np.array_equal(starts[0], starts[1])
    assert np.array_equal(starts[0], gnc.RocketLander().reset(seed=9)[0])


def test_cases_and_initial_states():
    env = gnc.RocketLander(case=3)
    assert np.array_equal(env.reset(seed=0)[0], env.reset(seed=1)[0])
    assert np.array_equal(env.reset(options={"case": 3})[0], gnc.RocketLander().reset(options={"case": 3})[0])
    obs, _ = env.reset(options={"initial": [0.5, 0.9, 0.0, -10.0, 0.0, 0.0]})
    assert obs.shape == (8,) and np.all(np.isfinite(obs))


def test_episodes_end_with_the_verdicts_in_the_info():
    env = gnc.RocketLander(case=1)
    env.reset(seed=0)
    for _ in range(1000):
        _, _, term, trunc, info = env.step(np.array([0.0, 0.0, 0.0], dtype=np.float32))
        if term or trunc:
            break
    assert term and not trunc
    assert info["end"] in {"body_contact", "below", "tilt", "out_x", "above", "asleep", "sea"}
    assert isinstance(info["thesis_landed"], bool) and np.isfinite(info["final_cost"])
    with pytest.raises(RuntimeError, match="finished episode"):
        env.step(np.zeros(3, dtype=np.float32))
    env = gnc.RocketLander(max_steps=5)
    env.reset(seed=0)
    flags = [env.step([0.5, 0.0, 0.0])[3] for _ in range(5)]
    assert flags == [False] * 4 + [True]


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: gnc.RocketLander(preset="bogus"), "preset"),
        (lambda: gnc.RocketLander(case=25), "1..=24"),
        (lambda: gnc.RocketLander(observation="pixels"), "observation"),
        (lambda: gnc.RocketLander(deck="huge"), "deck"),
        (lambda: gnc.RocketLander(max_steps=0), "max_steps"),
        (lambda: gnc.RocketLander(render_mode="human"), "render_mode"),
        (lambda: gnc.RocketLanderVec(0), "num_envs"),
        (lambda: gnc.RocketLanderVec(2, threads=0), "threads"),
        (lambda: gnc.RocketLanderVec(2, spin_us=-1.0), "spin_us"),
    ],
)
def test_bad_construction_raises_value_error(make, message):
    with pytest.raises(ValueError, match=message):
        make()


def test_bad_steps_and_resets_raise_value_error():
    env = gnc.RocketLander()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="3"):
        env.step([0.5, 0.0])
    with pytest.raises(ValueError, match="not finite"):
        env.step([np.nan, 0.0, 0.0])
    with pytest.raises(ValueError, match="expected 3 numbers"):
        env.step("full throttle")
    with pytest.raises(ValueError, match="unknown key"):
        env.reset(options={"cases": 2})
    with pytest.raises(ValueError, match="6"):
        env.reset(options={"initial": [0.5, 0.9]})
    # The episode goes on after a refused action.
    env.step([0.5, 0.0, 0.0])
    venv = gnc.RocketLanderVec(2)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        venv.step(np.zeros((2, 4)))
    with pytest.raises(ValueError, match="rows"):
        venv.step(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="not finite"):
        venv.step(np.array([[0.5, 0, 0], [np.inf, 0, 0]]))


def vector_trace(env, steps, seed):
    rng = np.random.default_rng(1)
    obs, _ = env.reset(seed=seed)
    trace = [obs.copy()]
    for _ in range(steps):
        a = rng.uniform(env.single_action_space.low, env.single_action_space.high, size=(env.num_envs, 3))
        obs, r, term, trunc, info = env.step(a.astype(np.float32))
        trace += [obs.copy(), r.copy(), term.copy(), trunc.copy()]
        if "final_cost" in info:
            trace += [info["_final_cost"].copy(), info["final_cost"][info["_final_cost"]]]
    return trace


def test_vector_env_equals_sync_vector_env_with_autoresets():
    n, steps = 4, 700
    mine = gnc.RocketLanderVec(n, max_steps=120)
    ref = SyncVectorEnv([lambda: gnc.RocketLander(max_steps=120)] * n, autoreset_mode=AutoresetMode.NEXT_STEP)
    a, b = vector_trace(mine, steps, 11), vector_trace(ref, steps, 11)
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        assert x.dtype == y.dtype or (x.dtype.kind == y.dtype.kind == "f"), (x.dtype, y.dtype)
        np.testing.assert_array_equal(x, y)
    # Episodes did end (and restart) in the run: the info carried their ends.
    assert sum(1 for x in a if x.dtype == bool and x.shape == (n,)) > 4 * steps // 2


def test_vector_env_does_not_depend_on_threads_or_spin():
    base = vector_trace(gnc.RocketLanderVec(5, max_steps=100, threads=1), 300, 2)
    for threads, spin in ((2, 0.0), (3, 20.0), (5, 200.0)):
        env = gnc.RocketLanderVec(5, max_steps=100, threads=threads, spin_us=spin)
        assert env.threads == threads
        other = vector_trace(env, 300, 2)
        for x, y in zip(base, other, strict=True):
            np.testing.assert_array_equal(x, y)


def test_vector_env_checks():
    """What check_env checks, for the vector API (check_env accepts only a gymnasium.Env)."""
    env = gnc.RocketLanderVec(3, seed=4)
    assert env.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert env.observation_space.shape == (3, 8) and env.action_space.shape == (3, 3)
    obs, info = env.reset(seed=7)
    assert obs.dtype == np.float32 and obs in env.observation_space and isinstance(info, dict)
    # Seeding: the same seed gives the same observations, another seed others.
    assert np.array_equal(obs, env.reset(seed=7)[0]) and not np.array_equal(obs, env.reset(seed=8)[0])
    obs, r, term, trunc, info = env.step(env.action_space.sample())
    assert obs in env.observation_space and r.dtype == np.float64 and r.shape == (3,)
    assert term.dtype == bool and trunc.dtype == bool and isinstance(info, dict)
    # Copy i is the single env seeded seed + i; a list of seeds sets each copy.
    single = gnc.RocketLander()
    assert np.array_equal(env.reset(seed=[5, 6, 7])[0][2], single.reset(seed=7)[0])
    env.close()


def test_record_video(tmp_path):
    pytest.importorskip("moviepy")
    env = gnc.RocketLander(render_mode="rgb_array", render_size=(240, 160), max_steps=60)
    env = gymnasium.wrappers.RecordVideo(env, str(tmp_path), episode_trigger=lambda k: True, disable_logger=True)
    env.reset(seed=0)
    for _ in range(60):
        _, _, term, trunc, _ = env.step(np.array([0.6, 0.0, 0.0], dtype=np.float32))
        if term or trunc:
            break
    env.close()
    videos = list(tmp_path.glob("*.mp4"))
    assert videos and videos[0].stat().st_size > 1000
