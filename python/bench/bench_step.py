"""Vectorized environment steps per second from Python: JointVectorEnv with
64 sub-environments of the paper's 4/4/4 scenario, random actions (drawn
beforehand, so that the figure is the environment's cost), copy=False.
Compare with the Rust kernel alone: `cargo bench --bench dglide_step --
mission_global_obs/4u4m4t` (one mission step and its global observation).

    python bench/bench_step.py [--envs 64] [--seconds 5]
"""

import argparse
import json
import time

import numpy as np

import glide


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--envs", type=int, default=64)
    p.add_argument("--seconds", type=float, default=5.0)
    a = p.parse_args()
    env = glide.JointVectorEnv(a.envs, copy=False)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    pool = [rng.uniform(-1, 1, size=env.action_space.shape).astype(np.float32) for _ in range(256)]
    for k in range(200):  # warm up
        env.step(pool[k % 256])
    calls, start = 0, time.perf_counter()
    while time.perf_counter() - start < a.seconds:
        for k in range(256):
            env.step(pool[k])
        calls += 256
    elapsed = time.perf_counter() - start
    sps = calls * a.envs / elapsed
    print(json.dumps({"envs": a.envs, "env_steps_per_s": round(sps), "us_per_call": round(1e6 * elapsed / calls, 2)}))


if __name__ == "__main__":
    main()
