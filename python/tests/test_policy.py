"""Policy files in Python: the Rust runtime's actions, the same episodes and
metrics as `glide eval`."""

import json
import subprocess

import numpy as np
import pytest

import glide
from glide.pettingzoo import ParallelEnv


def test_a_joint_policy_flies_the_episodes_glide_eval_flies(repo_root):
    path = repo_root / "docs/results/cglide-5m/policy.glpf"
    policy = glide.Policy(path)
    assert (policy.architecture, policy.obs_layout, policy.num_uavs) == ("joint", "global", 4)
    env = glide.JointEnv()
    for seed in range(1_000_000, 1_000_004):
        obs, _ = env.reset(seed=seed)
        ret, done = np.float32(0.0), False
        while not done:
            action = policy.act(obs)
            assert action.shape == (12,) and np.all(np.abs(action) <= 1)
            obs, reward, terminated, truncated, _ = env.step(action)
            ret = np.float32(ret + np.float32(reward))
            done = terminated or truncated
        # The episode return, as the kernel sums it in f32.
        assert glide.evaluate(str(path), episodes=1, seed=seed)["return"]["mean"] == float(ret)


def test_per_uav_actors_fly_the_pettingzoo_agents_as_glide_eval_does(repo_root):
    path = repo_root / "docs/results/dglide-5m/policy.glpf"
    policy = glide.Policy(path)
    assert (policy.architecture, policy.obs_layout) == ("per-uav", "local")
    env = ParallelEnv()
    for seed in range(1_000_000, 1_000_003):
        obs, _ = env.reset(seed=seed)
        ret = np.float32(0.0)
        while env.agents:
            actions = {a: policy.act(o, uav=env.possible_agents.index(a)) for a, o in obs.items()}
            obs, rewards, *_ = env.step(actions)
            ret = np.float32(ret + np.float32(next(iter(rewards.values()))))
        assert glide.evaluate(str(path), episodes=1, seed=seed)["return"]["mean"] == float(ret)


def test_batches_act_as_single_observations(repo_root):
    policy = glide.Policy(repo_root / "docs/results/cglide-5m/policy.glpf")
    obs = np.random.default_rng(0).uniform(-1, 1, size=(9, policy.obs_dim)).astype(np.float32)
    batch = policy.act(obs)
    for row, want in zip(obs, batch):
        np.testing.assert_array_equal(policy.act(row), want)
    with pytest.raises(ValueError):
        policy.act(obs[:, :-1])
    with pytest.raises(ValueError):
        glide.Policy(__file__)  # not a policy file


def test_evaluate_is_glide_eval(repo_root, glide_binary, tmp_path):
    path = str(repo_root / "docs/results/dglide-5m/policy.glpf")
    out = tmp_path / "eval.json"
    subprocess.run(
        [glide_binary, "eval", "--policy", path, "--episodes", "20", "--json", out],
        check=True,
        capture_output=True,
    )
    assert glide.evaluate(path, episodes=20) == json.loads(out.read_text())
    scripted = glide.evaluate("scripted", episodes=10, uavs=3, mines=2, targets=5)
    assert scripted["episodes"] == 10 and scripted["targets_destroyed"]["mean"] > 4
    with pytest.raises(ValueError, match="episodes"):
        glide.evaluate("scripted", episodes=0)
    # The policy file records 4 mines and 4 targets: 5 and 3 give observations
    # of the same length, and are refused before the first step.
    with pytest.raises(ValueError, match="made for 4 targets, the scenario has 3"):
        glide.evaluate(path, episodes=1, mines=5, targets=3)


def test_an_endless_file_is_refused_after_a_bounded_read():
    # /dev/zero never ends: glide.Policy reads at most one byte past the
    # largest valid policy file, then refuses it.
    with pytest.raises(ValueError, match="longer than the largest valid policy file"):
        glide.Policy("/dev/zero")
    assert glide._glide.MAX_POLICY_FILE_LEN > 100_000_000
