"""Paper-mission episodes that complete (every target down, every survivor
home: the kernel's ``EndReason::MissionComplete``) end as terminated through
every environment, flown by committed mission policies: random actions never
complete a mission."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.wrappers import PassiveEnvChecker
from pettingzoo.test import parallel_api_test

import glide
from conftest import ROOT
from glide.pettingzoo import ParallelEnv
from glide.sb3 import GlideVecEnv

MISSION = {"preset": "paper-mission"}
# Layouts from this seed on: the C-GLIDE policy completes 8 of the first 40.
SEED = 4_242_000
EPISODES = 40


@pytest.fixture(scope="module")
def joint_policy():
    return glide.Policy(ROOT / "docs/results/mission/mission-cglide-quiet-s1/policy.glpf")


@pytest.fixture(scope="module")
def local_policy():
    return glide.Policy(ROOT / "docs/results/mission/mission-dglide-quiet-s1/policy.glpf")


def fly_joint_env(policy, episodes):
    """(steps, terminated, truncated, metrics) per episode of ``JointEnv``."""
    env = glide.JointEnv(**MISSION)
    obs, _ = env.reset(seed=SEED)
    ends = []
    for _ in range(episodes):
        steps = 0
        while True:
            obs, _, terminated, truncated, info = env.step(policy.act(obs))
            steps += 1
            if terminated or truncated:
                break
        assert terminated != truncated, "exactly one flag at an end"
        ends.append((steps, terminated, truncated, info["episode_metrics"]))
        # Stepping on is refused: the episode is over.
        with pytest.raises(ValueError, match="episode is over"):
            env.step(policy.act(obs))
        obs, _ = env.reset()
    return ends


def test_a_completed_mission_is_terminated_in_joint_env(joint_policy):
    ends = fly_joint_env(joint_policy, EPISODES)
    completed = [e for e in ends if e[3]["end"] == "mission_complete"]
    assert len(completed) >= 1, "the policy completes some of these missions"
    for steps, terminated, truncated, m in ends:
        if m["end"] == "mission_complete":
            assert terminated and not truncated
            assert m["mission_success"] and m["success"]
            assert m["uavs_home"] == m["live_uavs"] >= 1
        else:
            # Under the mission rules the last target does not end an episode.
            assert m["end"] == "time_limit" and truncated and not terminated
            assert not m["mission_success"]
    print(f"JointEnv: {len(completed)} of {len(ends)} missions completed")


def test_joint_vector_env_reports_the_completion_and_resets(joint_policy):
    """Sub-environment i of JointVectorEnv(n) flies JointEnv(episode_stride=n)'s
    layouts: the same episodes end at the same steps, with the same flags, and
    the next step is Gymnasium's autoreset (reward 0, no flag)."""
    n, episodes_each = 4, 3
    want = []
    for i in range(n):
        env = glide.JointEnv(episode_stride=n, **MISSION)
        obs, _ = env.reset(seed=SEED + i)
        ends = []
        while len(ends) < episodes_each:
            steps = 0
            while True:
                obs, _, term, trunc, _ = env.step(joint_policy.act(obs))
                steps += 1
                if term or trunc:
                    break
            ends.append((steps, term, trunc))
            obs, _ = env.reset()
        want.append(ends)

    venv = glide.JointVectorEnv(n, **MISSION)
    obs, _ = venv.reset(seed=SEED)
    got = [[] for _ in range(n)]
    steps = np.zeros(n, dtype=int)
    resetting = np.zeros(n, dtype=bool)
    while any(len(g) < episodes_each for g in got):
        obs, reward, term, trunc, _ = venv.step(joint_policy.act(obs))
        for i in range(n):
            if resetting[i]:
                assert reward[i] == 0.0 and not term[i] and not trunc[i]
                resetting[i] = False
                continue
            steps[i] += 1
            if term[i] or trunc[i]:
                if len(got[i]) < episodes_each:
                    got[i].append((int(steps[i]), bool(term[i]), bool(trunc[i])))
                steps[i] = 0
                resetting[i] = True
    assert got == want
    assert any(t for ends in got for (_, t, _) in ends), "a completed mission among them"


def test_glide_vec_env_reports_a_completion_as_done_without_truncation(joint_policy):
    n = 4
    venv = GlideVecEnv(n, **MISSION)
    venv.seed(SEED)
    obs = venv.reset()
    completed = truncated = 0
    for _ in range(3 * 300):
        obs, _, dones, infos = venv.step(joint_policy.act(obs))
        for i in np.flatnonzero(dones):
            assert "terminal_observation" in infos[i]
            if infos[i]["TimeLimit.truncated"]:
                truncated += 1
            else:
                completed += 1
    assert completed >= 1 and truncated >= 1, (completed, truncated)


def local_actions(env, policy):
    obs = env._observations()
    return {a: policy.act(o, uav=env._index[a]) for a, o in obs.items()}


def test_a_completed_mission_terminates_every_agent_in_parallel_env(local_policy):
    env = ParallelEnv(**MISSION)
    env.reset(seed=SEED)
    completed = 0
    for _ in range(EPISODES):
        while env.agents:
            acting = list(env.agents)
            _, _, terms, truncs, infos = env.step(local_actions(env, local_policy))
            if any(truncs.values()):
                assert not any(terms[a] for a in acting if truncs[a])
        m = env._m.metrics(0)
        if m["end"] == "mission_complete":
            completed += 1
            assert all(terms[a] for a in acting) and not any(truncs.values())
        env.reset()
    assert completed >= 1, "the D-GLIDE policy completes some of these missions"
    print(f"ParallelEnv: {completed} of {EPISODES} missions completed")


class FlyPolicy(gym.ActionWrapper):
    """Replaces the checker's random actions by the policy's, so that the
    checker sees missions end by completion."""

    def __init__(self, env, policy):
        super().__init__(env)
        self._policy = policy
        self._obs = None

    def reset(self, **kwargs):
        self._obs, info = self.env.reset(**kwargs)
        return self._obs, info

    def step(self, action):
        out = self.env.step(self.action(action))
        self._obs = out[0]
        return out

    def action(self, action):
        return self._policy.act(self._obs)


def test_gymnasium_passive_checker_passes_on_completing_missions(joint_policy):
    """Gymnasium's checker of every step's outputs over whole episodes, some
    completed (its `check_env` on the paper mission: test_gymnasium.py)."""
    checked = PassiveEnvChecker(FlyPolicy(glide.JointEnv(**MISSION), joint_policy))
    checked.reset(seed=SEED)
    completed = 0
    for _ in range(EPISODES):
        while True:
            _, _, term, trunc, info = checked.step(checked.action_space.sample())
            if term or trunc:
                break
        completed += info["episode_metrics"]["end"] == "mission_complete"
        checked.reset()
    assert completed >= 1


def completing_layouts(policy, count):
    """The first ``count`` layouts from ``SEED`` on whose mission ``policy``
    completes in ParallelEnv."""
    env, found = ParallelEnv(**MISSION), []
    seed = SEED
    while len(found) < count:
        assert seed < SEED + 200, f"the policy completed {len(found)} of 200 missions"
        env.reset(seed=seed)
        while env.agents:
            env.step(local_actions(env, policy))
        if env._m.metrics(0)["end"] == "mission_complete":
            found.append(seed)
        seed += 1
    return found


class LocalPolicyParallelEnv(ParallelEnv):
    """ParallelEnv flying the D-GLIDE policy whatever the test sends, on
    layouts where it completes the mission."""

    def __init__(self, policy, layouts, **scenario):
        super().__init__(**scenario)
        self._policy = policy
        self._layouts = list(layouts)
        self._next = 0
        self.completed = 0

    def reset(self, seed=None, options=None):
        # The API test's seeds pick among the completing layouts.
        pick = self._next if seed is None else seed
        self._next += 1
        return super().reset(seed=self._layouts[pick % len(self._layouts)], options=options)

    def step(self, actions):
        out = super().step(local_actions(self, self._policy))
        if not self.agents and self._m.metrics(0)["end"] == "mission_complete":
            self.completed += 1
        return out


def test_pettingzoo_api_test_passes_on_completing_missions(local_policy):
    env = LocalPolicyParallelEnv(local_policy, completing_layouts(local_policy, 2), **MISSION)
    parallel_api_test(env, num_cycles=EPISODES * 300)
    assert env.completed >= 1, "the API test saw a mission completed"
