"""PettingZoo: D-GLIDE, one agent per UAV on its local view."""

import functools

import gymnasium as gym
import numpy as np
from pettingzoo import ParallelEnv as _ParallelEnv

from . import _glide
from .envs import OBS_BOUND


class ParallelEnv(_ParallelEnv):
    """One mission, an agent ``uav_<i>`` per UAV. Each agent observes its
    D-GLIDE local view (its own state, what the base broadcast, the age of that
    news) and acts 3 normalized accelerations; every agent receives the team
    reward. A UAV destroyed by a mine is terminated and leaves ``agents``; when
    every target is destroyed (under the mission's rules: and every survivor
    is home) the remaining agents terminate, at the step limit
    they are truncated. ``state()`` is the global state, for a centralized
    critic. An agent without an action flies zero acceleration.
    ``reset(seed=s)`` flies layout ``s``; a reset without a seed the next one.
    With mixed fleets (``min_uavs``, ...: ``glide.JointEnv``) ``possible_agents``
    are the largest fleet's and each episode's ``agents`` the first
    ``counts[0]`` of them (``infos[a]["counts"]``); the others never appear.

    Scenario arguments as ``glide.JointEnv``."""

    metadata = {"name": "glide_dglide_v0", "render_modes": []}

    def __init__(self, **scenario):
        self._m = _glide.Missions(1, **scenario)
        n = self._m.num_uavs
        self.possible_agents = [f"uav_{i}" for i in range(n)]
        self.agents = []
        self._index = {a: i for i, a in enumerate(self.possible_agents)}
        self._local = np.zeros((n, self._m.local_obs_dim), dtype=np.float32)
        self._live = np.zeros(n, dtype=np.bool_)
        self._state = np.zeros(self._m.global_obs_dim, dtype=np.float32)
        self._actions = np.zeros((n, 3), dtype=np.float32)
        self.state_space = gym.spaces.Box(
            -OBS_BOUND, OBS_BOUND, shape=(self._m.global_obs_dim,), dtype=np.float32
        )
        self._seeded = False

    @functools.lru_cache(maxsize=None)
    def observation_space(self, agent):
        return gym.spaces.Box(-OBS_BOUND, OBS_BOUND, shape=(self._m.local_obs_dim,), dtype=np.float32)

    @functools.lru_cache(maxsize=None)
    def action_space(self, agent):
        return gym.spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)

    def _observations(self):
        self._m.write_local(0, self._local, self._live)
        return {a: self._local[self._index[a]].copy() for a in self.agents}

    def reset(self, seed=None, options=None):
        if getattr(self, "_closed", False):
            raise RuntimeError("ParallelEnv.reset after close")
        if seed is not None:
            self._m.reset(int(seed))
        elif not self._seeded:
            self._m.reset(int(np.random.default_rng().integers(0, 2**63)))
        else:
            self._m.reset_env(0)
        self._seeded = True
        counts = self._m.counts(0)
        self.agents = list(self.possible_agents[: counts[0]])
        obs = self._observations()
        return obs, {a: {"counts": counts} for a in self.agents}

    def step(self, actions):
        if getattr(self, "_closed", False):
            raise RuntimeError("ParallelEnv.step after close")
        if not self._seeded:
            raise RuntimeError("ParallelEnv.step before reset: call reset() first")
        unknown = sorted(set(actions) - set(self._index))
        if unknown:
            raise ValueError(f"actions for unknown agents {unknown}; the agents are {self.possible_agents}")
        self._actions.fill(0.0)
        for agent, a in actions.items():
            a = np.asarray(a, dtype=np.float32)
            if a.shape != (3,):
                raise ValueError(f"action of {agent}: shape {a.shape}; expected (3,)")
            # A destroyed or landed UAV's action is ignored by the kernel.
            self._actions[self._index[agent]] = a
        acting = list(self.agents)
        reward, terminated, truncated = self._m.step_env(0, self._actions)
        self._m.write_local(0, self._local, self._live)
        observations = {a: self._local[self._index[a]].copy() for a in acting}
        rewards = {a: float(reward) for a in acting}
        terminations = {a: bool(terminated or not self._live[self._index[a]]) for a in acting}
        truncations = {a: bool(truncated and not terminations[a]) for a in acting}
        infos = {a: {} for a in acting}
        if terminated or truncated:
            metrics = self._m.metrics(0)
            for a in acting:
                infos[a] = {"episode_metrics": metrics}
            self.agents = []
        else:
            self.agents = [a for a in acting if self._live[self._index[a]]]
        return observations, rewards, terminations, truncations, infos

    def state(self):
        self._m.write_state(0, self._state)
        return self._state.copy()

    def close(self):
        # Closed for good: a later step or reset is an error, not a silent run.
        self._closed = True
