#!/usr/bin/env bash
# The second test command: what needs PyTorch, which the first one
# (scripts/test.sh) does not install, because its Linux wheels on PyPI pull in
# the CUDA libraries (about 6 GB installed) beyond CI's budget. Stable-Baselines3's PPO
# trains on glide.sb3.GlideVecEnv (python/tests_torch/test_sb3.py: it must lift
# the return on a one-UAV scenario within 10 minutes), its policy goes out
# through torch.onnx.export and back in through `glide import`, and flies
# glide's runtime and `glide eval`; RLlib's multi-agent PPO trains on
# glide.pettingzoo.ParallelEnv (test_rllib.py: on a two-UAV scenario RLlib's
# mean episode return, last 3 of 20 iterations against the first 3, up by more
# than 40, the iterations within 10 minutes).
#
# Needs what scripts/test.sh needs (Rust, Python 3.9-3.13 with venv and pip) and
# about 6 GB of disk for <target dir>/py-torch; installs PyTorch,
# Stable-Baselines3, RLlib, ONNX and the Python test dependencies there from PyPI
# (GLIDE_TORCH_VENV names another virtual environment to use instead).
set -euo pipefail
cd "$(dirname "$0")/.."

. scripts/lib/bounded.sh

command -v python3 >/dev/null && python3 -c "import venv, ensurepip" 2>/dev/null || {
    echo "error: needs python3 (3.9-3.13) with venv and pip (Debian: python3 python3-venv)" >&2
    exit 1
}
command -v cargo >/dev/null || { echo "error: needs Rust through rustup (https://rustup.rs)" >&2; exit 1; }

TARGET_DIR=${CARGO_TARGET_DIR:-target}
VENV=${GLIDE_TORCH_VENV:-$TARGET_DIR/py-torch}
# Pinned: the versions these tests were written and measured with.
# (RLlib pins Gymnasium 1.2.2, which the other packages accept.)
DEPS="torch==2.16.0 stable-baselines3==2.9.2 ray[rllib]==2.61.0 onnx==1.24.0 pytest==9.2.0 numpy==2.4.6 gymnasium==1.2.2 pettingzoo==1.28.0 maturin==1.16.0 onnxruntime==1.32.0"

step "PyTorch, Stable-Baselines3 and RLlib in $VENV"
if [ ! -x "$VENV/bin/python" ]; then
    echo "creating $VENV (python3 -m venv); installing $DEPS from PyPI (about 6 GB with CUDA's libraries)"
    python3 -m venv "$VENV"
fi
bounded 3600 "pip install of PyTorch and the test dependencies" \
    "$VENV/bin/pip" install --quiet --disable-pip-version-check $DEPS

step "the glide command line and the Python package"
bounded 3600 "cargo build --release -p glide-tools" cargo build --release -p glide-tools --bin glide
bounded 1800 "pip install ./python (maturin's build)" \
    env PATH="$VENV/bin:$PATH" "$VENV/bin/pip" install --quiet --disable-pip-version-check \
    --no-build-isolation --force-reinstall --no-deps ./python

step "the PyTorch tests (python/tests_torch)"
(cd python && bounded 1800 "the PyTorch tests" \
    env GLIDE_BIN="$(cd .. && realpath "$TARGET_DIR")/release/glide" "$VENV/bin/python" -m pytest -q -s -W ignore::DeprecationWarning tests_torch)
echo "the PyTorch tests passed"
