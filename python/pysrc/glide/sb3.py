"""A Stable-Baselines3 ``VecEnv`` over glide's Rust missions (the joint view).

``GlideVecEnv(num_envs, **scenario)`` steps ``num_envs`` missions in one Rust
call and follows SB3's conventions: same-step autoreset (the observation
returned for a sub-environment whose episode just ended is its next episode's
first one), the last observation in ``infos[i]["terminal_observation"]``,
``infos[i]["TimeLimit.truncated"]`` for the step limit, ``dones`` for either
end, and ``seed(s)`` for the next ``reset``: sub-environment ``i``'s ``k``-th
episode after it is the layout ``s + i + k * num_envs``, as
``DummyVecEnv([lambda: glide.JointEnv(episode_stride=num_envs)] * num_envs)``
seeded ``s`` flies them.

It subclasses SB3's ``VecEnv`` when Stable-Baselines3 is installed (pass it to
``PPO("MlpPolicy", GlideVecEnv(8))``); without SB3 it is a plain class with the
same interface.
"""

import numpy as np

from . import _glide
from .envs import _spaces

try:
    from stable_baselines3.common.vec_env import VecEnv as _Base
except ImportError:  # SB3 (and torch) not installed: the same interface, standalone.

    class _Base:
        def __init__(self, num_envs, observation_space, action_space):
            self.num_envs = num_envs
            self.observation_space = observation_space
            self.action_space = action_space

        def step(self, actions):
            self.step_async(actions)
            return self.step_wait()


class GlideVecEnv(_Base):
    """``num_envs`` missions as one SB3 ``VecEnv`` (see the module's docs)."""

    def __init__(self, num_envs, **scenario):
        self._m = _glide.Missions(int(num_envs), **scenario)
        obs_space, act_space = _spaces(self._m)
        super().__init__(self._m.num_envs, obs_space, act_space)
        n, d = self._m.num_envs, self._m.global_obs_dim
        self._obs = np.zeros((n, d), dtype=np.float32)
        self._final = np.zeros((n, d), dtype=np.float32)
        self._rewards = np.zeros(n, dtype=np.float32)
        self._terminated = np.zeros(n, dtype=np.bool_)
        self._truncated = np.zeros(n, dtype=np.bool_)
        self._actions = np.zeros((n, 3 * self._m.num_uavs), dtype=np.float32)
        self._next_seed = None

    def seed(self, seed=None):
        """The layouts of the next ``reset`` start at ``seed`` (sub-environment
        ``i`` at ``seed + i``); returns those seeds."""
        if seed is None:
            seed = int(np.random.default_rng().integers(0, 2**63))
        self._next_seed = int(seed)
        return [self._next_seed + i for i in range(self.num_envs)]

    def reset(self):
        if self._next_seed is None:
            self.seed()
        self._m.reset(self._next_seed)
        self._next_seed = None
        self._m.write_global(self._obs)
        return self._obs.copy()

    def step_async(self, actions):
        np.copyto(self._actions, np.asarray(actions, dtype=np.float32).reshape(self._actions.shape))

    def step_wait(self):
        self._m.step_same_step(
            self._actions, self._obs, self._rewards, self._terminated, self._truncated, self._final
        )
        dones = self._terminated | self._truncated
        infos = [{} for _ in range(self.num_envs)]
        for i in np.flatnonzero(dones):
            infos[i]["terminal_observation"] = self._final[i].copy()
            infos[i]["TimeLimit.truncated"] = bool(self._truncated[i] and not self._terminated[i])
        return self._obs.copy(), self._rewards.copy(), dones, infos

    def close(self):
        pass

    def get_attr(self, attr_name, indices=None):
        return [getattr(self, attr_name) for _ in self._indices(indices)]

    def set_attr(self, attr_name, value, indices=None):
        setattr(self, attr_name, value)

    def env_method(self, method_name, *method_args, indices=None, **method_kwargs):
        # The sub-environments live in Rust, without Python objects of their
        # own: a method is the vector's, called once per index asked for.
        method = getattr(self, method_name)
        return [method(*method_args, **method_kwargs) for _ in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False for _ in self._indices(indices)]

    def _indices(self, indices):
        if indices is None:
            return range(self.num_envs)
        if isinstance(indices, int):
            return [indices]
        return indices
