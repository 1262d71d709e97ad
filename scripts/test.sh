#!/usr/bin/env bash
# The whole glide test suite: formatting, lints, every test in release mode
# (the reference replay, determinism, properties, communication, the policy
# runtime, the onboard test and the C firmware in the loop in QEMU, unit tests),
# the C header check, the fuzz targets for a short bounded time, and the no_std
# crates built for the Cortex-M4F target. Installs what it needs (the rustup
# target, Debian's qemu-system-arm and gcc-arm-none-eabi, cargo-fuzz, cbindgen,
# Ray from PyPI into target/py-ray for the sweep's Ray executor test, Debian's
# chromium for the replay page's test; pytest, NumPy, Gymnasium, PettingZoo
# and maturin from PyPI into target/py-glide for the Python package).
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n==> %s\n' "$*"; }

TARGET=thumbv7em-none-eabihf
step "checking the $TARGET Rust target"
if ! command -v rustup >/dev/null; then
    echo "error: rustup is needed to add the $TARGET target; install Rust with rustup" >&2
    exit 1
fi
if ! rustup target list --installed | grep -qx "$TARGET"; then
    echo "installing the $TARGET target (rustup target add $TARGET)"
    rustup target add "$TARGET"
fi

step "checking qemu-system-arm (the onboard test runs its firmware in it)"
if ! command -v qemu-system-arm >/dev/null; then
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
        echo "installing qemu-system-arm from Debian (apt-get install qemu-system-arm)"
        apt-get update -qq
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends qemu-system-arm
    else
        echo "error: qemu-system-arm is missing; install it (Debian: sudo apt-get install qemu-system-arm)" >&2
        exit 1
    fi
fi
qemu-system-arm --version | head -n 1

step "checking arm-none-eabi-gcc (the C firmware in the loop is built with it)"
if ! command -v arm-none-eabi-gcc >/dev/null; then
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
        echo "installing Debian's gcc-arm-none-eabi and libnewlib-arm-none-eabi (apt-get install)"
        apt-get update -qq
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
            gcc-arm-none-eabi libnewlib-arm-none-eabi
    else
        echo "error: arm-none-eabi-gcc is missing; install it (Debian: sudo apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi)" >&2
        exit 1
    fi
fi
arm-none-eabi-gcc --version | head -n 1

step "checking chromium (the replay page is tested in a headless browser)"
if ! command -v chromium >/dev/null; then
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
        echo "installing Debian's chromium (apt-get install chromium)"
        apt-get update -qq
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends chromium
    else
        echo "error: chromium is missing; install it (Debian: sudo apt-get install chromium)" >&2
        exit 1
    fi
fi
chromium --version 2>/dev/null | head -n 1

# The Ray executor's test starts a real (local) Ray cluster.
RAY_VERSION=2.61.0
step "checking Ray $RAY_VERSION in target/py-ray (the sweep's Ray executor test)"
if ! target/py-ray/bin/python -c "import ray, sys; sys.exit(ray.__version__ != '$RAY_VERSION')" 2>/dev/null; then
    if ! command -v python3 >/dev/null; then
        echo "error: python3 is missing; install Python 3.9-3.13 with venv and pip" >&2
        exit 1
    fi
    echo "installing ray==$RAY_VERSION from PyPI into target/py-ray (python3 -m venv; pip install)"
    rm -rf target/py-ray
    python3 -m venv target/py-ray
    target/py-ray/bin/pip install --quiet --disable-pip-version-check "ray==$RAY_VERSION"
fi
export GLIDE_PYTHON="$PWD/target/py-ray/bin/python"
"$GLIDE_PYTHON" -c "import ray; print('ray', ray.__version__)"

step "cargo fmt --check"
cargo fmt --all --check
(cd tests/onboard && cargo fmt --check)
(cd fuzz && cargo fmt --check)

step "cargo clippy (warnings are errors)"
cargo clippy --workspace --all-targets --release -- -D warnings
(cd tests/onboard && GLIDE_ONBOARD_POLICY=/dev/null GLIDE_ONBOARD_MISSION_POLICY=/dev/null cargo clippy --release -- -D warnings)

step "cargo test --workspace --release"
cargo test --workspace --release

step "the Python package: pip install ./python into target/py-glide, then its pytest suite"
# Pinned, so that the ecosystem's checkers are the same on every machine.
PY_TEST_DEPS="pytest==9.2.0 numpy==2.4.6 gymnasium==1.4.0 pettingzoo==1.28.0 maturin==1.16.0"
if [ ! -x target/py-glide/bin/python ]; then
    echo "creating target/py-glide (python3 -m venv) and installing $PY_TEST_DEPS from PyPI"
    python3 -m venv target/py-glide
fi
target/py-glide/bin/pip install --quiet --disable-pip-version-check $PY_TEST_DEPS
# No build isolation: maturin builds with the workspace's target directory.
PATH="$PWD/target/py-glide/bin:$PATH" target/py-glide/bin/pip install --quiet --disable-pip-version-check \
    --no-build-isolation --force-reinstall --no-deps ./python
# target/release/glide is the binary `cargo test --workspace --release` built for the
# trainer's integration tests; a separate `cargo build -p glide-trainer` would unify
# features differently and rebuild burn.
(cd python && GLIDE_BIN="$PWD/../target/release/glide" ../target/py-glide/bin/python -m pytest -q tests)

step "the pinned trajectory hashes in the debug profile too"
cargo test -p glide-kernel --test determinism

step "the C header: ffi/include/glide.h must be what cbindgen generates from ffi/src/lib.rs"
if ! command -v cbindgen >/dev/null; then
    echo "installing cbindgen from crates.io (cargo install cbindgen --locked)"
    cargo install cbindgen --locked
fi
header=$(mktemp)
cbindgen --quiet --config ffi/cbindgen.toml --crate glide-ffi --output "$header"
if ! diff -u ffi/include/glide.h "$header"; then
    echo "error: ffi/include/glide.h is stale; regenerate it: cbindgen --config ffi/cbindgen.toml --crate glide-ffi --output ffi/include/glide.h" >&2
    exit 1
fi
echo "the committed header is the generated one"

step "fuzzing the policy parser and the wire decoders, 15 s each (libFuzzer, stable Rust)"
if ! command -v cargo-fuzz >/dev/null; then
    echo "installing cargo-fuzz from crates.io (cargo install cargo-fuzz --locked)"
    cargo install cargo-fuzz --locked
fi
for target in policy_parse wire_decode; do
    log=$(mktemp)
    if (cd fuzz && cargo fuzz run "$target" -s none -- -max_total_time=15) > "$log" 2>&1; then
        tail -n 2 "$log"
    else
        cat "$log"
        echo "error: fuzz target $target failed to build or found a crash (above)" >&2
        exit 1
    fi
done

step "building glide-kernel, glide-policy-runtime, glide-pilot and the glide-ffi staticlib for $TARGET"
cargo build --release -p glide-kernel -p glide-policy-runtime -p glide-pilot -p glide-ffi --target "$TARGET"
if grep -rn "extern crate alloc" kernel/src policy-runtime/src pilot/src ffi/src; then
    echo "error: the no_std crates must not use alloc" >&2
    exit 1
fi
echo "kernel, runtime, pilot and the C ABI build for $TARGET without alloc"

step "all checks passed"
