"""D-GLIDE under PettingZoo's own API and seed tests, and dead UAVs."""

import numpy as np
from pettingzoo.test import parallel_api_test, parallel_seed_test

from glide.pettingzoo import ParallelEnv


def test_parallel_api_test_passes():
    parallel_api_test(ParallelEnv(), num_cycles=1000)
    parallel_api_test(ParallelEnv(uavs=3, mines=6, targets=2, max_steps=60), num_cycles=500)
    parallel_api_test(ParallelEnv(preset="paper-mission"), num_cycles=300)


def test_parallel_seed_test_passes():
    parallel_seed_test(lambda: ParallelEnv(max_steps=50))


def test_a_destroyed_uav_terminates_and_leaves_the_agents():
    env = ParallelEnv(uavs=4, mines=8, targets=4)
    rng = np.random.default_rng(0)
    for seed in range(50):
        obs, _ = env.reset(seed=seed)
        assert set(obs) == set(env.possible_agents)
        while env.agents:
            acting = list(env.agents)
            actions = {a: rng.uniform(-1, 1, 3).astype(np.float32) for a in acting}
            obs, rewards, terms, truncs, infos = env.step(actions)
            assert set(obs) == set(acting) == set(rewards) == set(terms) == set(truncs)
            assert len(set(rewards.values())) == 1, "one team reward"
            dead = [a for a in acting if terms[a]]
            if dead and env.agents:
                # Mid-episode: the destroyed UAV left the agents, the others fly
                # on, and the global state marks it (its live flag, the first of
                # its 7 values after 4 targets and 8 mines of 3 values each).
                assert not set(dead) & set(env.agents)
                i = env.possible_agents.index(dead[0])
                assert env.state()[3 * 4 + 3 * 8 + 7 * i] == 0.0
                return
    raise AssertionError("no UAV was destroyed while others flew on in 50 random episodes")


def test_misuse_is_an_error_not_a_silent_run():
    import pytest

    env = ParallelEnv()
    with pytest.raises(RuntimeError, match="before reset"):
        env.step({})
    env.reset(seed=3)
    # A typo would fly zero acceleration: refused, naming it.
    with pytest.raises(ValueError, match="uav_9"):
        env.step({"uav_9": np.zeros(3, dtype=np.float32)})
    with pytest.raises(ValueError, match="shape"):
        env.step({"uav_0": np.zeros(6, dtype=np.float32)})
    env.close()
    with pytest.raises(RuntimeError, match="after close"):
        env.step({})


def test_mixed_fleets_fly_each_episodes_own_fleet():
    """With min_uavs (and mines, targets), each episode's agents are the first
    counts[0] of the largest fleet's, its observations padded to that fleet's
    length, and it flies the mission a fixed env of its counts flies on the
    same layout: the same rewards and ends under the same actions."""
    kw = dict(uavs=4, mines=4, targets=4, max_steps=40)
    env = ParallelEnv(min_uavs=1, min_mines=0, min_targets=1, **kw)
    dim = env.observation_space("uav_0").shape[0]
    rng = np.random.default_rng(1)
    seen = set()
    for seed in range(16):
        obs, infos = env.reset(seed=seed)
        counts = infos[env.agents[0]]["counts"]
        seen.add(counts)
        assert env.agents == env.possible_agents[: counts[0]]
        fixed = ParallelEnv(**{**kw, "uavs": counts[0], "mines": counts[1], "targets": counts[2]})
        fixed.reset(seed=seed)
        while env.agents:
            assert all(o.shape == (dim,) for o in obs.values())
            actions = {a: rng.uniform(-1, 1, 3).astype(np.float32) for a in env.agents}
            obs, rewards, terms, truncs, _ = env.step(actions)
            _, f_rewards, f_terms, f_truncs, _ = fixed.step(actions)
            assert (rewards, terms, truncs) == (f_rewards, f_terms, f_truncs)
    assert len(seen) >= 6, seen
    parallel_api_test(ParallelEnv(min_uavs=1, min_mines=0, max_steps=60), num_cycles=300)


def test_a_fleet_minimum_out_of_range_is_refused_naming_it():
    import pytest

    with pytest.raises(ValueError, match="min_uavs"):
        ParallelEnv(min_uavs=0)
    with pytest.raises(ValueError, match="min_mines"):
        ParallelEnv(mines=2, min_mines=3)
