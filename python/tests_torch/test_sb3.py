"""Stable-Baselines3 trains on glide (the second test command,
scripts/test_torch.sh, which installs PyTorch): its PPO on
``glide.sb3.GlideVecEnv`` learns to reach a target within a bounded time; the
trained policy, exported by ``torch.onnx.export`` and brought in by ``glide
import``, flies glide's runtime with PyTorch's actions within the bound of
python/tests/test_onnx_import.py, and ``glide eval`` of it beats the
untrained policy as PyTorch's does."""

import json
import subprocess
import time

import numpy as np
import torch
from stable_baselines3 import PPO

import glide
from glide.sb3 import GlideVecEnv
from test_onnx_import import dense_bound

SCENARIO = dict(uavs=1, mines=0, targets=1, max_steps=60)
FLAGS = ["--uavs", "1", "--mines", "0", "--targets", "1", "--max-steps", "60"]
EPISODES, FIRST = 50, 1_000_000  # the evaluation layouts (training's start at the seed, 3)
STEPS, BUDGET_S = 90_000, 600


def returns(act):
    """Mean return of the deterministic policy `act` over the evaluation layouts."""
    env = glide.JointEnv(**SCENARIO)
    total = 0.0
    for e in range(EPISODES):
        obs, _ = env.reset(seed=FIRST + e)
        done = False
        while not done:
            obs, r, terminated, truncated, _ = env.step(act(obs))
            total += r
            done = terminated or truncated
    return total / EPISODES


class Actor(torch.nn.Module):
    """The SB3 policy's deterministic mean: features, the actor's MLP, the action net."""

    def __init__(self, policy):
        super().__init__()
        self.policy = policy

    def forward(self, obs):
        p = self.policy
        return p.action_net(p.mlp_extractor.forward_actor(p.extract_features(obs, p.pi_features_extractor)))


def bound(layers, obs):
    """The exact mean (float64) and the bound e on each value, from an exact input."""
    return dense_bound(layers, obs.astype(np.float64), np.zeros(obs.shape))


def test_sb3_ppo_learns_on_glide_and_its_policy_flies_on_glides_runtime(glide_binary, tmp_path):
    torch.manual_seed(3)
    env = GlideVecEnv(8, **SCENARIO)
    env.seed(3)
    model = PPO(
        "MlpPolicy", env, n_steps=256, batch_size=512, n_epochs=10, learning_rate=3e-4, seed=3,
        device="cpu", verbose=0,
        policy_kwargs=dict(activation_fn=torch.nn.ReLU, net_arch=dict(pi=[64, 64], vf=[64, 64])),
    )
    act = lambda o: model.predict(o, deterministic=True)[0]  # noqa: E731
    before = returns(act)
    start = time.monotonic()
    model.learn(STEPS)
    took = time.monotonic() - start
    after = returns(act)
    print(f"SB3 PPO on GlideVecEnv: return {before:.1f} -> {after:.1f} over {EPISODES} evaluation "
          f"layouts after {STEPS} steps in {took:.0f} s")
    assert took < BUDGET_S, took
    assert after > before + 10, (before, after)

    path = tmp_path / "sb3.onnx"
    obs_dim = env.observation_space.shape[0]
    torch.onnx.export(Actor(model.policy).eval(), torch.zeros(1, obs_dim), str(path), input_names=["obs"],
                      output_names=["actions"], dynamic_axes={"obs": {0: "batch"}}, dynamo=False)
    out = subprocess.run([str(glide_binary), "import", str(path), "--architecture", "cglide",
                          "--out", str(tmp_path / "sb3.glpf"), *FLAGS],
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    print(out.stdout.strip())
    policy = glide.Policy(tmp_path / "sb3.glpf")
    layers = [(m.weight.detach().numpy(), m.bias.detach().numpy())
              for m in [*model.policy.mlp_extractor.policy_net, model.policy.action_net]
              if isinstance(m, torch.nn.Linear)]
    rng = np.random.default_rng(4)
    obs = np.concatenate([rng.uniform(-1.5, 1.5, (256, obs_dim)),
                          np.stack([glide.JointEnv(**SCENARIO).reset(seed=FIRST + e)[0] for e in range(64)])])
    obs = obs.astype(np.float32)
    with torch.no_grad():
        theirs = np.clip(Actor(model.policy)(torch.from_numpy(obs)).numpy(), -1, 1)
    ours = policy.act(obs)
    exact, e = bound(layers, obs)
    assert np.all(np.abs(ours - np.clip(exact, -1, 1)) <= e)
    assert np.all(np.abs(theirs - np.clip(exact, -1, 1)) <= e)
    print(f"largest |PyTorch - runtime| {np.max(np.abs(theirs - ours)):.3g} (bound up to {np.max(2 * e):.3g})")

    ev = subprocess.run([str(glide_binary), "eval", "--policy", str(tmp_path / "sb3.glpf"), "--episodes",
                         str(EPISODES), "--seed", str(FIRST), "--json", str(tmp_path / "eval.json"), *FLAGS],
                        capture_output=True, text=True)
    assert ev.returncode == 0, ev.stderr
    flown = json.loads((tmp_path / "eval.json").read_text())["return"]["mean"]
    print(f"glide eval of the imported policy: return {flown:.1f} (PyTorch's: {after:.1f})")
    assert flown > before + 10, (before, flown)
