"""The CleanRL-style example (examples/ppo_joint.py): its hand-written
gradient matches finite differences, and a short run learns."""

import importlib.util
import pathlib

import numpy as np

EXAMPLE = pathlib.Path(__file__).resolve().parents[1] / "examples" / "ppo_joint.py"


def load():
    spec = importlib.util.spec_from_file_location("ppo_joint", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_ppo_gradient_matches_finite_differences():
    ppo = load()
    args = ppo.parse_args(["--ent-coef", "0.01", "--clip-coef", "0.2"])
    rng = np.random.default_rng(0)
    obs_dim, act_dim, hidden, m = 7, 3, 5, 32
    actor = ppo.mlp_init(rng, [obs_dim, hidden, hidden, act_dim], 0.5)
    critic = ppo.mlp_init(rng, [obs_dim, hidden, hidden, 1], 1.0)
    log_std = rng.normal(0, 0.3, act_dim)
    obs = rng.normal(size=(m, obs_dim))
    act = rng.normal(size=(m, act_dim))
    mean = ppo.mlp_forward(actor, obs)[0]
    # Old log-probabilities near the current ones, so that both sides of the clip occur.
    logp = -0.5 * np.sum(((act - mean) / np.exp(log_std)) ** 2 + 2 * log_std + np.log(2 * np.pi), axis=1)
    batch = (obs, act, logp + rng.normal(0, 0.3, m), rng.normal(size=m), rng.normal(size=m))
    params = actor + critic + [log_std]
    _, grads = ppo.ppo_loss(actor, critic, log_std, batch, args)
    eps, checked = 1e-6, 0
    for p, g in zip(params, grads):
        for k in rng.choice(p.size, size=min(4, p.size), replace=False):
            old = p.flat[k]
            p.flat[k] = old + eps
            up = ppo.ppo_loss(actor, critic, log_std, batch, args)[0]
            p.flat[k] = old - eps
            down = ppo.ppo_loss(actor, critic, log_std, batch, args)[0]
            p.flat[k] = old
            numeric = (up - down) / (2 * eps)
            assert abs(numeric - g.flat[k]) <= 1e-5 + 1e-4 * abs(numeric), (numeric, g.flat[k])
            checked += 1
    assert checked > 40


def test_a_short_run_learns_to_reach_one_target():
    ppo = load()
    returns = ppo.main(["--total-steps", "90000", "--num-envs", "8", "--uavs", "1", "--mines", "0",
                        "--targets", "1", "--max-steps", "60", "--seed", "3"])
    first, last = np.mean(returns[:50]), np.mean(returns[-50:])
    assert last > first + 10, (first, last)
