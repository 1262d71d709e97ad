"""GlideVecEnv against Stable-Baselines3's DummyVecEnv conventions, written out
here (SB3 itself needs torch, about 5 GB from PyPI, which the test command does
not install): same-step autoreset, the last observation in
``terminal_observation``, ``TimeLimit.truncated``, ``seed`` for the next reset."""

import numpy as np

import glide
from glide.sb3 import GlideVecEnv


class DummyVecEnvOfJointEnvs:
    """What SB3's DummyVecEnv does with gymnasium envs (stable_baselines3
    common/vec_env/dummy_vec_env.py, step_wait and reset)."""

    def __init__(self, n, **scenario):
        self.envs = [glide.JointEnv(episode_stride=n, **scenario) for _ in range(n)]
        self.seeds = [None] * n

    def seed(self, s):
        self.seeds = [s + i for i in range(len(self.envs))]

    def reset(self):
        obs = [env.reset(seed=s)[0] for env, s in zip(self.envs, self.seeds)]
        self.seeds = [None] * len(self.envs)
        return np.stack(obs)

    def step(self, actions):
        obs, rewards, dones, infos = [], [], [], []
        for env, a in zip(self.envs, actions):
            o, r, terminated, truncated, info = env.step(a)
            done = terminated or truncated
            info = {}
            if done:
                info["TimeLimit.truncated"] = truncated and not terminated
                info["terminal_observation"] = o
                o, _ = env.reset()
            obs.append(o)
            rewards.append(r)
            dones.append(done)
            infos.append(info)
        return np.stack(obs), np.array(rewards, np.float32), np.array(dones), infos


def test_glide_vec_env_follows_dummy_vec_env():
    n, kwargs = 3, dict(max_steps=8, uavs=2, mines=2, targets=1)
    ours, theirs = GlideVecEnv(n, **kwargs), DummyVecEnvOfJointEnvs(n, **kwargs)
    assert ours.seed(11) == [11, 12, 13]
    theirs.seed(11)
    np.testing.assert_array_equal(ours.reset(), theirs.reset())
    rng = np.random.default_rng(5)
    ends = truncations = 0
    for _ in range(60):
        a = rng.uniform(-1, 1, size=(n, 6)).astype(np.float32)
        o1, r1, d1, i1 = ours.step(a)
        o2, r2, d2, i2 = theirs.step(a)
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(r1, r2)
        np.testing.assert_array_equal(d1, d2)
        for x, y in zip(i1, i2):
            assert x.keys() == y.keys()
            if "terminal_observation" in x:
                np.testing.assert_array_equal(x["terminal_observation"], y["terminal_observation"])
                assert x["TimeLimit.truncated"] == y["TimeLimit.truncated"]
                truncations += x["TimeLimit.truncated"]
        ends += int(d1.sum())
    assert ends >= 2 * n and truncations > 0
    assert ours.get_attr("num_envs") == [n] * n
    assert ours.env_is_wrapped(object) == [False] * n
    assert ours.env_method("seed", 3, indices=[0]) == [[3, 4, 5]]
