"""Python and Rust agree bit for bit: the episode of tests/python_parity.rs
(3 sub-environments of the paper scenario with a 40-step limit, seed 42, 120
steps of splitmix64 actions), flown through JointVectorEnv, hashed the same
way (FNV-1a over every observation, reward and end flag), gives the value
that the Rust test pins on the kernel's Mission."""

import numpy as np

import glide

PARITY_HASH = 0x11381C1B7B41F879
MASK = (1 << 64) - 1


class Fnv1a:
    def __init__(self):
        self.h = 0xCBF29CE484222325

    def write(self, data):
        h = self.h
        for b in data:
            h = ((h ^ b) * 0x100000001B3) & MASK
        self.h = h


def splitmix64(state):
    state = (state + 0x9E3779B97F4A7C15) & MASK
    z = state
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK
    return state, z ^ (z >> 31)


def test_python_and_rust_fly_the_same_bits():
    n, seed, steps = 3, 42, 120
    env = glide.JointVectorEnv(n, max_steps=40)
    obs, _ = env.reset(seed=seed)
    h = Fnv1a()
    h.write(obs.astype("<f4").tobytes())
    rng, a_dim = 7, 3 * 4
    ends = 0
    for _ in range(steps):
        actions = np.empty((n, a_dim), dtype=np.float32)
        for k in range(n * a_dim):
            rng, x = splitmix64(rng)
            actions.flat[k] = np.float32(x >> 40) / np.float32(16_777_216.0) * np.float32(2.0) - np.float32(1.0)
        obs, rewards, terminated, truncated, _ = env.step(actions)
        for i in range(n):
            h.write(obs[i].astype("<f4").tobytes())
            h.write(np.float32(rewards[i]).astype("<f4").tobytes())
            h.write(bytes([int(terminated[i]), int(truncated[i])]))
        ends += int(np.sum(terminated | truncated))
    assert ends >= 2 * n
    assert h.h == PARITY_HASH, hex(h.h)
