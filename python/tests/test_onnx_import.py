"""`glide import`: an MLP actor written as `torch.onnx.export` writes a
Stable-Baselines3 policy (VecNormalize's normalization baked in as `Sub`,
`Div`, `Clip`; `Linear` layers as `Gemm` with `transB = 1`; ReLU; the action
net last) becomes a policy file that glide's runtime flies, with ONNX
Runtime's actions within a bound derived from the arithmetic (docs/onnx.md,
"ONNX in"); `glide eval` flies it; what is not such an actor is refused by name.

The model is written here, by a protobuf writer of this file's own, with
seeded weights of PyTorch's `Linear` initialization: PyTorch itself is not
installed by the test command (its Linux wheels on PyPI pull in the CUDA
libraries, gigabytes), so no network here was trained by it.

The bound, as in test_onnx.py, from `c = o - m` (one float32 subtraction,
the same in both): the runtime multiplies by the stored `1 / s` (two
roundings), ONNX Runtime divides (one), so each normalized value is within
`(2u + u^2) |c / s|` of the exact quotient; `Clip` is 1-Lipschitz; then per
layer `e' = |W|^T e + g(n+1) (|W|^T (|x| + e) + |b|)`.
"""

import os
import struct
import subprocess

import numpy as np
import pytest

if os.environ.get("CI") == "true":
    import onnxruntime as ort
else:
    ort = pytest.importorskip("onnxruntime", reason="pip install onnxruntime (scripts/test.sh does)")

import glide  # noqa: E402
from test_onnx import U, gamma, recorded  # noqa: E402


def _varint(v):
    out = bytearray()
    while v >= 0x80:
        out.append((v & 0x7F) | 0x80)
        v >>= 7
    out.append(v)
    return bytes(out)


def _bytes(field, b):
    return _varint(field << 3 | 2) + _varint(len(b)) + b


def _str(field, s):
    return _bytes(field, s.encode())


def _int(field, v):
    return _varint(field << 3) + _varint(v)


def _tensor(name, a):
    a = np.asarray(a, "<f4")
    return b"".join(_int(1, d) for d in a.shape) + _int(2, 1) + _str(8, name) + _bytes(9, a.tobytes())


def _node(op, ins, out, name, trans_b=False):
    b = b"".join(_str(1, i) for i in ins) + _str(2, out) + _str(3, name) + _str(4, op)
    if trans_b:
        b += _bytes(5, _str(1, "transB") + _int(3, 1) + _int(20, 2))
    return b


def _value_info(name, width):
    dim_batch = _bytes(1, _str(2, "batch"))
    dim = _bytes(1, _int(1, width))
    tensor = _int(1, 1) + _bytes(2, dim_batch + dim)
    return _str(1, name) + _bytes(2, _bytes(1, tensor))


class _Uniform:
    """Seeded uniform numbers from a 64-bit xorshift, not NumPy's generator,
    so that the fixtures below do not depend on NumPy's version."""

    def __init__(self, seed):
        self.state = (seed * 0x9E3779B97F4A7C15 + 1) % 2**64

    def uniform(self, lo, hi, shape):
        n = int(np.prod(shape))
        out = np.empty(n)
        for i in range(n):
            x = self.state
            x ^= (x << 13) % 2**64
            x ^= x >> 7
            x ^= (x << 17) % 2**64
            self.state = x
            out[i] = lo + (hi - lo) * ((x >> 11) / 2.0**53)
        return out.reshape(shape)


def sb3_actor(d_in, d_out, seed, extra=(), id_inputs=0):
    """The ONNX bytes of an SB3-style actor and its parameters
    (mean, std, [(W [out, in], b)]); the last `id_inputs` inputs (a one-hot
    UAV id) pass the normalization unchanged."""
    rng = _Uniform(seed)
    mean = rng.uniform(-0.2, 0.2, d_in).astype(np.float32)
    std = np.sqrt(rng.uniform(0.05, 2.0, d_in) + 1e-8).astype(np.float32)
    if id_inputs:
        mean[-id_inputs:], std[-id_inputs:] = 0.0, 1.0
    layers = []
    for a, b in [(d_in, 64), (64, 64), (64, d_out)]:
        k = 1 / np.sqrt(a)  # torch.nn.Linear's initialization
        layers.append((rng.uniform(-k, k, (b, a)).astype(np.float32), rng.uniform(-k, k, b).astype(np.float32)))
    inits = [_tensor("obs_rms.mean", mean), _tensor("obs_rms.std", std),
             _tensor("clip_lo", np.float32(-10.0)), _tensor("clip_hi", np.float32(10.0))]
    nodes = [_node("Sub", ["obs", "obs_rms.mean"], "c", "/Sub"),
             _node("Div", ["c", "obs_rms.std"], "s", "/Div"),
             _node("Clip", ["s", "clip_lo", "clip_hi"], "x", "/Clip")]
    names = ["mlp_extractor.policy_net.0", "mlp_extractor.policy_net.2", "action_net"]
    x = "x"
    for k, ((w, b), name) in enumerate(zip(layers, names)):
        inits += [_tensor(f"{name}.weight", w), _tensor(f"{name}.bias", b)]
        y = "actions" if k == 2 else f"z{k}"
        nodes.append(_node("Gemm", [x, f"{name}.weight", f"{name}.bias"], y, f"/{name}/Gemm", trans_b=True))
        x = y
        if k < 2:
            nodes.append(_node("Relu", [x], f"h{k}", f"/Relu_{k}"))
            x = f"h{k}"
    nodes += [_node(op, [x], f"{op}_out", f"/{op}") for op in extra]
    graph = (b"".join(_bytes(1, n) for n in nodes) + _str(2, "torch_jit")
             + b"".join(_bytes(5, t) for t in inits)
             + _bytes(11, _value_info("obs", d_in)) + _bytes(12, _value_info("actions", d_out)))
    opset = _str(1, "") + _int(2, 17)
    model = _int(1, 8) + _str(2, "pytorch") + _bytes(7, graph) + _bytes(8, opset)
    return model, (mean, std, layers)


def exact_and_bound(params, obs):
    mean, std, layers = params
    c = (obs - mean).astype(np.float32).astype(np.float64)  # one float32 subtraction, as both do
    x = c / std.astype(np.float64)
    e = (2 * U + U * U) * np.abs(x)
    return dense_bound(layers, np.clip(x, -10, 10), e)


def dense_bound(layers, x, e):
    """The exact mean (float64) of a ReLU MLP of PyTorch-layout `layers`
    ([(W [out, in], b)]) on `x`, and the bound on each value, from the bound
    `e` on `x` (the module's docs)."""
    for k, (w, b) in enumerate(layers):
        w, b = w.T.astype(np.float64), b.astype(np.float64)
        aw = np.abs(w)
        e = e @ aw + gamma(w.shape[0] + 1) * ((np.abs(x) + e) @ aw + np.abs(b))
        x = x @ w + b
        if k < len(layers) - 1:
            x = np.maximum(x, 0.0)
    return x, e


CASES = {"cglide": ("joint", 52, 12), "dglide": ("per-uav", 53, 3), "dglide-shared": ("shared", 57, 3)}


@pytest.mark.parametrize("architecture", sorted(CASES))
def test_an_sb3_style_actor_flies_as_onnx_runtime_computes_it(architecture, glide_binary, repo_root, tmp_path):
    name, d_in, d_out = CASES[architecture]
    model, params = sb3_actor(d_in, d_out, seed=len(architecture), id_inputs=4 if name == "shared" else 0)
    (tmp_path / "actor.onnx").write_bytes(model)
    out = subprocess.run(
        [str(glide_binary), "import", str(tmp_path / "actor.onnx"), "--architecture", architecture,
         "--out", str(tmp_path / "actor.glpf")],
        capture_output=True, text=True, check=True,
    ).stdout
    assert "wrote" in out and "[64, 64] Relu" in out and "normalized input" in out, out
    policy = glide.Policy(tmp_path / "actor.glpf")
    assert policy.architecture == name and policy.num_uavs == 4
    session = ort.InferenceSession(str(tmp_path / "actor.onnx"), providers=["CPUExecutionProvider"])
    rng = np.random.default_rng(3)
    obs_dim = policy.obs_dim
    random = rng.uniform(-1.5, 1.5, (256, obs_dim)).astype(np.float32)
    flown = recorded(policy, "paper")
    largest = widest = 0.0
    uavs = [0] if name == "joint" else range(policy.num_uavs)
    for k in uavs:
        obs = np.concatenate([random, flown[k]])
        onnx_in = obs
        if name == "shared":
            onnx_in = np.concatenate([obs, np.tile(np.eye(4, dtype=np.float32)[k], (len(obs), 1))], 1)
        (onnx_mean,) = session.run(["actions"], {"obs": onnx_in})
        runtime = policy.act(obs, uav=k)
        exact, e = exact_and_bound(params, onnx_in)
        assert np.all(np.abs(onnx_mean - exact) <= e)
        assert np.all(np.abs(runtime - np.clip(exact, -1, 1)) <= e)
        assert np.all(np.abs(runtime - np.clip(onnx_mean, -1, 1)) <= 2 * e)
        largest = max(largest, float(np.max(np.abs(runtime - np.clip(onnx_mean, -1, 1)))))
        widest = max(widest, float(np.max(2 * e)))
    print(f"{architecture}: largest |ONNX Runtime - runtime| {largest:.3g} (bound up to {widest:.3g})")
    if architecture == "dglide":
        # The fixtures the onboard test flies on the emulated Cortex-M4F
        # (tests/onboard.rs): this model and what glide import made of it;
        # GLIDE_FIXTURES_REWRITE=1 writes them anew.
        fixtures = repo_root / "tests" / "fixtures"
        for made, kept in [(model, "sb3-actor-dglide.onnx"), ((tmp_path / "actor.glpf").read_bytes(), "sb3-actor-dglide.glpf")]:
            if os.environ.get("GLIDE_FIXTURES_REWRITE") == "1":
                (fixtures / kept).write_bytes(made)
            assert (fixtures / kept).read_bytes() == made, f"{kept} is stale: GLIDE_FIXTURES_REWRITE=1 rewrites it"
    # glide eval flies it.
    ev = subprocess.run(
        [str(glide_binary), "eval", "--policy", str(tmp_path / "actor.glpf"), "--episodes", "3"],
        capture_output=True, text=True,
    )
    assert ev.returncode == 0, ev.stderr
    assert "targets" in ev.stdout, ev.stdout


def test_what_glide_cannot_fly_is_refused_by_name(glide_binary, tmp_path):
    def run(model, *args):
        (tmp_path / "m.onnx").write_bytes(model)
        return subprocess.run(
            [str(glide_binary), "import", str(tmp_path / "m.onnx"), "--out", str(tmp_path / "m.glpf"), *args],
            capture_output=True, text=True,
        )

    sigmoid, _ = sb3_actor(52, 12, seed=1, extra=["Sigmoid"])
    r = run(sigmoid, "--architecture", "cglide")
    assert r.returncode != 0 and "operator Sigmoid (node /Sigmoid)" in r.stderr, r.stderr
    ok, _ = sb3_actor(52, 12, seed=1)
    r = run(ok, "--architecture", "cglide", "--preset", "paper-mission")
    assert r.returncode != 0 and "reads 52 values" in r.stderr and "with the mission block" in r.stderr, r.stderr
    r = run(ok, "--architecture", "dglide")
    assert r.returncode != 0 and "reads 52 values" in r.stderr and "reads 53" in r.stderr, r.stderr
    assert not (tmp_path / "m.glpf").exists()
