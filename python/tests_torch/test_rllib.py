"""A multi-agent library trains on glide's PettingZoo environment (the second
test command, scripts/test_torch.sh): RLlib's PPO (Ray 2.61, its new API
stack, PyTorch) on ``glide.pettingzoo.ParallelEnv`` through RLlib's own
``ParallelPettingZooEnv`` adapter, one policy that every UAV agent shares,
must lift the mean episode return on a two-UAV scenario within a bounded
time."""

import time

import pytest

ray = pytest.importorskip("ray", reason="scripts/test_torch.sh installs ray[rllib]")
from ray.rllib.algorithms.ppo import PPOConfig  # noqa: E402
from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv  # noqa: E402
from ray.tune.registry import register_env  # noqa: E402

import glide.pettingzoo  # noqa: E402

SCENARIO = dict(uavs=2, mines=0, targets=1, max_steps=60)
ITERATIONS, BUDGET_S = 20, 600


def test_rllib_ppo_learns_on_the_pettingzoo_env():
    register_env("glide_pz", lambda cfg: ParallelPettingZooEnv(glide.pettingzoo.ParallelEnv(**SCENARIO)))
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        config = (
            PPOConfig()
            .environment("glide_pz")
            .framework("torch")
            .env_runners(num_env_runners=0, num_envs_per_env_runner=1)
            .multi_agent(policies={"shared"}, policy_mapping_fn=lambda agent_id, episode, **kw: "shared")
            .training(train_batch_size_per_learner=2048, minibatch_size=256, num_epochs=10, lr=3e-4)
            .debugging(seed=3)
        )
        algo = config.build_algo()
        start = time.monotonic()
        returns = []
        for _ in range(ITERATIONS):
            returns.append(algo.train()["env_runners"]["episode_return_mean"])
        took = time.monotonic() - start
        algo.stop()
    finally:
        ray.shutdown()
    first, last = sum(returns[:3]) / 3, sum(returns[-3:]) / 3
    print(f"RLlib PPO on glide.pettingzoo.ParallelEnv (2 UAVs, 1 target): episode return "
          f"{first:.1f} -> {last:.1f} over {ITERATIONS} iterations of 2048 steps in {took:.0f} s")
    assert took < BUDGET_S, took
    assert last > first + 40, returns
