"""Gymnasium environments over glide's Rust missions (the joint, C-GLIDE view)."""

import threading

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import _glide

_SCENARIO_DOC = """Scenario arguments: ``preset`` ``"paper"`` (4 UAVs, 4 mines, 4
    targets, metres), ``"reference"`` or ``"paper-mission"``, then any field of
    the kernel's scenario specification by its name (``glide.SCENARIO_FIELDS``
    lists them with their units; the keys of a TOML ``[scenario]`` table):
    counts (``uavs``, ``mines``, ``targets``), the arena and ranges
    (``length_m``, ``detection_range_m``, ...), ``max_steps``,
    ``broadcast_period_steps``, the mission rules (``return_to_base``,
    ``threat``, ``battery``, ``battery_capacity_j``, ``hover_power_w``), the
    links (``report_drop_probability``, ``report_delay_steps``,
    ``broadcast_drop_probability``, ``broadcast_delay_steps``) and
    ``reward_weights`` (a dict of terms). An invalid value raises
    ``ValueError`` naming the argument.

    Mixed fleets: ``min_uavs``, ``min_mines``, ``min_targets`` (each left
    out: the scenario's count) make each episode draw its counts uniformly
    from the minimum to the scenario's, from its layout seed. The spaces are
    the scenario's, the largest fleet's: every observation is padded, each
    entity the episode lacks all zeros (a destroyed target, a destroyed mine,
    a dead UAV), and the actions of the UAVs it lacks are ignored; the info
    says the episode's ``counts`` (UAVs, mines, targets), so that the first
    ``counts[0]`` UAVs' slots are the episode's (the mask)."""


# Every observed value lies in [-2, 2]: positions are divided by floor(size/2)
# and stay inside the arena [floor(-size/2), floor(size/2)], velocities by the
# per-axis speed limit, flags and the broadcast age are in [0, 1].
OBS_BOUND = 2.0


def _spaces(m):
    obs = gym.spaces.Box(-OBS_BOUND, OBS_BOUND, shape=(m.global_obs_dim,), dtype=np.float32)
    act = gym.spaces.Box(-1.0, 1.0, shape=(3 * m.num_uavs,), dtype=np.float32)
    return obs, act


class JointEnv(gym.Env):
    __doc__ = (
        "One mission, the joint view: the observation is the global state "
        "(``3T + 3M + 7N`` values), the action 3 normalized accelerations per "
        "UAV, the reward the team's. ``terminated``: every target destroyed "
        "(under the mission's rules also every surviving UAV home); "
        "``truncated``: the step limit. ``reset(seed=s)`` flies layout ``s``; "
        "each reset without a seed the layout ``episode_stride`` further (so "
        "``SyncVectorEnv`` of ``JointEnv(episode_stride=n)`` seeded ``s`` flies "
        "the layouts of ``JointVectorEnv(n)`` seeded ``s``).\n\n    " + _SCENARIO_DOC
    )

    metadata = {"render_modes": []}

    def __init__(self, episode_stride=1, **scenario):
        self._m = _glide.Missions(1, episode_stride=int(episode_stride), **scenario)
        self.observation_space, self.action_space = _spaces(self._m)
        self._obs = np.zeros((1, self._m.global_obs_dim), dtype=np.float32)
        self._seeded = False

    def _observe(self):
        self._m.write_global(self._obs)
        return self._obs[0].copy()

    def _info(self):
        return {"layout_seed": self._m.episode_seed(0), "counts": self._m.counts(0)}

    def reset(self, *, seed=None, options=None):
        if getattr(self, "_closed", False):
            raise RuntimeError("JointEnv.reset after close")
        super().reset(seed=seed)
        if seed is not None:
            self._m.reset(int(seed))
        elif not self._seeded:
            self._m.reset(int(self.np_random.integers(0, 2**63)))
        else:
            self._m.reset_env(0)
        self._seeded = True
        return self._observe(), self._info()

    def close(self):
        # Closed for good: a later step or reset is an error, not a silent run.
        self._closed = True
        super().close()

    def step(self, action):
        if getattr(self, "_closed", False):
            raise RuntimeError("JointEnv.step after close")
        if not self._seeded:
            raise RuntimeError("JointEnv.step before reset: call reset() first")
        a = np.ascontiguousarray(action, dtype=np.float32)
        if a.shape != self.action_space.shape:
            raise ValueError(f"action: shape {a.shape}; expected {self.action_space.shape}")
        a = a.reshape(self._m.num_uavs, 3)
        reward, terminated, truncated = self._m.step_env(0, a)
        info = self._info()
        if terminated or truncated:
            info["episode_metrics"] = self._m.metrics(0)
        return self._observe(), float(reward), terminated, truncated, info


class JointVectorEnv(VectorEnv):
    __doc__ = (
        "``num_envs`` missions stepped in Rust in one call (the GIL released), "
        "the joint view of ``JointEnv``; observations and rewards are written "
        "into preallocated NumPy arrays. Gymnasium's next-step autoreset: the "
        "call after a sub-environment's episode ends starts its next episode "
        "(that action is ignored, reward 0, both flags false). ``copy=False`` "
        "returns the internal arrays themselves (overwritten by the next call), "
        "without a copy. Calls from several threads are safe: they run one at a "
        "time (a lock held from the copy of the actions to the end of the Rust "
        "call, which releases the GIL). ``reset(seed=s)``: sub-environment ``i``'s ``k``-th "
        "episode is layout ``s + i + k * num_envs``.\n\n    " + _SCENARIO_DOC
    )

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs, copy=True, **scenario):
        self._m = _glide.Missions(int(num_envs), **scenario)
        self.num_envs = self._m.num_envs
        self.single_observation_space, self.single_action_space = _spaces(self._m)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.copy = copy
        n = self.num_envs
        self._obs = np.zeros((n, self._m.global_obs_dim), dtype=np.float32)
        self._rewards = np.zeros(n, dtype=np.float32)
        self._terminated = np.zeros(n, dtype=np.bool_)
        self._truncated = np.zeros(n, dtype=np.bool_)
        self._actions = np.zeros((n, 3 * self._m.num_uavs), dtype=np.float32)
        # One call at a time: the shared action buffer and the Rust state are
        # used with the GIL released.
        self._lock = threading.Lock()
        self._reset_done = False

    def _out(self, a):
        return a.copy() if self.copy else a

    def reset(self, *, seed=None, options=None):
        if self.closed:
            raise RuntimeError("JointVectorEnv.reset after close")
        if seed is not None and not isinstance(seed, (int, np.integer)):
            raise TypeError("seed: one int (sub-environment i's first layout is seed + i), or None")
        super().reset(seed=seed)
        if seed is None:
            seed = int(self.np_random.integers(0, 2**63))
        with self._lock:
            self._m.reset(int(seed))
            self._reset_done = True
            self._m.write_global(self._obs)
            return self._out(self._obs), self._infos()

    def _infos(self):
        """With mixed fleets, each sub-environment's episode's counts (its
        UAVs are the first counts[i][0] slots); none otherwise."""
        if not self._m.mixed:
            return {}
        counts = np.array([self._m.counts(i) for i in range(self.num_envs)], dtype=np.int64)
        return {"counts": counts, "_counts": np.ones(self.num_envs, dtype=np.bool_)}

    def step(self, actions):
        with self._lock:
            if self.closed:
                raise RuntimeError("JointVectorEnv.step after close")
            if not self._reset_done:
                raise RuntimeError("JointVectorEnv.step before reset: call reset() first")
            a = actions
            if not (isinstance(a, np.ndarray) and a.dtype == np.float32 and a.flags.c_contiguous
                    and a.shape == self._actions.shape):
                a = np.asarray(actions, dtype=np.float32)
                if a.shape != self._actions.shape:
                    raise ValueError(f"actions: shape {a.shape}; expected {self._actions.shape}")
                np.copyto(self._actions, a)
                a = self._actions
            self._m.step(a, self._obs, self._rewards, self._terminated, self._truncated)
            return (
                self._out(self._obs),
                self._out(self._rewards),
                self._out(self._terminated),
                self._out(self._truncated),
                self._infos(),
            )
