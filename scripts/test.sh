#!/usr/bin/env bash
# The whole glide test suite: formatting, the docs' results tables against
# docs/results/ (scripts/doc_tables.py --check), lints, every test in release mode
# (the reference replay, determinism, properties, communication, the policy
# runtime, the onboard test and the C firmware in the loop in QEMU, unit tests),
# the C header check, the fuzz targets for a short bounded time, and the no_std
# crates built for the Cortex-M4F target.
#
# Needs: Rust >= 1.95 through rustup; Python 3.9-3.13 with venv and pip; GNU
# coreutils' timeout; network access to crates.io, PyPI and (unless they are
# installed already) Debian's archive. Installs what it needs: the rustup
# target; Debian's qemu-system-arm, gcc-arm-none-eabi, libnewlib-arm-none-eabi
# and chromium (as root with apt-get; otherwise they must be installed);
# cargo-fuzz and cbindgen from crates.io; Ray from PyPI into
# <target dir>/py-ray for the sweep's Ray executor test; pytest, NumPy,
# Gymnasium, PettingZoo, maturin, ONNX Runtime and TensorBoard from PyPI into
# <target dir>/py-glide for the Python package (and the checks of the ONNX
# export and the event files). The target directory is cargo's (CARGO_TARGET_DIR is
# honoured). Every step that waits on something external is bounded by a
# timeout and says so when it runs out.
set -euo pipefail
cd "$(dirname "$0")/.."

# step, and bounded SECONDS WHAT COMMAND... (every external wait bounded).
. scripts/lib/bounded.sh

step "checking what the test command needs"
missing=()
command -v timeout >/dev/null || missing+=("GNU coreutils' timeout (Debian: coreutils)")
if ! command -v rustup >/dev/null || ! command -v cargo >/dev/null; then
    missing+=("Rust through rustup (https://rustup.rs), 1.95 or newer")
else
    rust_minor=$(cargo --version | sed -E 's/^cargo 1\.([0-9]+).*/\1/')
    if [ "${rust_minor:-0}" -lt 95 ] 2>/dev/null; then
        missing+=("Rust 1.95 or newer (this is $(cargo --version); rustup update stable)")
    fi
fi
if ! command -v python3 >/dev/null; then
    missing+=("python3 3.9-3.13 with venv and pip (Debian: python3 python3-venv)")
elif ! python3 -c "import sys; sys.exit(not (3, 9) <= sys.version_info[:2] <= (3, 13))"; then
    missing+=("Python 3.9-3.13 as python3 (this is $(python3 --version 2>&1))")
elif ! python3 -c "import venv, ensurepip" 2>/dev/null; then
    missing+=("Python's venv module with ensurepip (Debian: python3-venv)")
fi
can_apt=false
if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then can_apt=true; fi
debian_missing=()
command -v qemu-system-arm >/dev/null || debian_missing+=(qemu-system-arm)
if ! command -v arm-none-eabi-gcc >/dev/null; then
    debian_missing+=(gcc-arm-none-eabi libnewlib-arm-none-eabi)
elif [ ! -f "$(arm-none-eabi-gcc -print-file-name=libc.a)" ]; then
    # The compiler without newlib answers the bare name.
    debian_missing+=(libnewlib-arm-none-eabi)
fi
command -v chromium >/dev/null || debian_missing+=(chromium)
# aarch64: a cross linker and user-mode emulation, for the NEON kernels' tests.
command -v qemu-aarch64 >/dev/null || debian_missing+=(qemu-user)
if ! command -v aarch64-linux-gnu-gcc >/dev/null || [ ! -d /usr/aarch64-linux-gnu/lib ]; then
    debian_missing+=(gcc-aarch64-linux-gnu libc6-dev-arm64-cross)
fi
if [ ${#debian_missing[@]} -gt 0 ] && ! $can_apt; then
    missing+=("${debian_missing[*]} (not root with apt-get, so not installed here: sudo apt-get install ${debian_missing[*]})")
fi
if [ ${#missing[@]} -gt 0 ]; then
    echo "error: the test command needs:" >&2
    printf '  - %s\n' "${missing[@]}" >&2
    exit 1
fi
echo "rust: $(cargo --version); python: $(python3 --version 2>&1); Debian packages to install: ${debian_missing[*]:-none}"

# Cargo's target directory (CARGO_TARGET_DIR or a config's build.target-dir included).
TARGET_DIR=$(bounded 600 "cargo metadata" cargo metadata --format-version 1 --no-deps |
    python3 -c 'import json, sys; print(json.load(sys.stdin)["target_directory"])')
echo "target directory: $TARGET_DIR"

if [ ${#debian_missing[@]} -gt 0 ]; then
    step "installing ${debian_missing[*]} from Debian (apt-get install)"
    bounded 900 "apt-get update" apt-get update -qq
    bounded 1800 "apt-get install" env DEBIAN_FRONTEND=noninteractive \
        apt-get install -y -qq --no-install-recommends "${debian_missing[@]}"
fi
qemu-system-arm --version | head -n 1
arm-none-eabi-gcc --version | head -n 1
bounded 120 "chromium --version" sh -c 'chromium --version 2>/dev/null' | head -n 1

TARGET=thumbv7em-none-eabihf
step "checking the $TARGET Rust target"
if ! command -v rustup >/dev/null; then
    echo "error: rustup is needed to add the $TARGET target; install Rust with rustup" >&2
    exit 1
fi
for t in "$TARGET" aarch64-unknown-linux-gnu; do
    if ! rustup target list --installed | grep -qx "$t"; then
        echo "installing the $t target (rustup target add $t)"
        bounded 600 "rustup target add $t" rustup target add "$t"
    fi
done

# The Ray executor's test starts a real (local) Ray cluster.
RAY_VERSION=2.61.0
PY_RAY="$TARGET_DIR/py-ray"
step "checking Ray $RAY_VERSION in $PY_RAY (the sweep's Ray executor test)"
if ! timeout 300 "$PY_RAY/bin/python" -c "import ray, sys; sys.exit(ray.__version__ != '$RAY_VERSION')" 2>/dev/null; then
    echo "installing ray==$RAY_VERSION from PyPI into $PY_RAY (python3 -m venv; pip install)"
    rm -rf "$PY_RAY"
    mkdir -p "$TARGET_DIR"
    python3 -m venv "$PY_RAY"
    bounded 1200 "pip install ray" "$PY_RAY/bin/pip" install --quiet --disable-pip-version-check "ray==$RAY_VERSION"
fi
export GLIDE_PYTHON="$PY_RAY/bin/python"
bounded 300 "import ray" "$GLIDE_PYTHON" -c "import ray; print('ray', ray.__version__)"

step "cargo fmt --check"
bounded 600 "cargo fmt" cargo fmt --all --check
(cd tests/onboard && bounded 600 "cargo fmt (tests/onboard)" cargo fmt --check)
(cd fuzz && bounded 600 "cargo fmt (fuzz)" cargo fmt --check)

step "the docs' results tables: what scripts/doc_tables.py generates from docs/results/"
bounded 120 "doc tables" python3 scripts/doc_tables.py --check
bounded 120 "doc tables self-test" python3 scripts/doc_tables.py --self-test

step "no import circle between the modules of any crate (scripts/import_circles.py)"
bounded 60 "import circles" python3 scripts/import_circles.py
bounded 60 "import circles self-test" python3 scripts/import_circles.py --self-test

step "cargo clippy (warnings are errors)"
bounded 3600 "cargo clippy" cargo clippy --workspace --all-targets --release -- -D warnings
(cd tests/onboard && bounded 1200 "cargo clippy (tests/onboard)" \
    env GLIDE_ONBOARD_POLICY=/dev/null GLIDE_ONBOARD_MISSION_POLICY=/dev/null cargo clippy --release -- -D warnings)

step "the glide binary with overflow checks (profile release-checked), for the configuration fuzz"
bounded 1800 "cargo build --profile release-checked" \
    cargo build --profile release-checked -p glide-tools --bin glide
export GLIDE_CHECKED_BIN="$TARGET_DIR/release-checked/glide"

step "cargo test --workspace --release"
# Bounded as a whole (each test that waits on QEMU, Chromium or Ray bounds its own wait).
bounded 4200 "cargo test --workspace --release" cargo test --workspace --release

PY_GLIDE="$TARGET_DIR/py-glide"
step "the Python package: pip install ./python into $PY_GLIDE, then its pytest suite"
# Pinned, so that the ecosystem's checkers are the same on every machine.
PY_TEST_DEPS="pytest==9.2.0 numpy==2.4.6 gymnasium==1.4.0 pettingzoo==1.28.0 maturin==1.16.0 onnxruntime==1.32.0 tensorboard==2.20.0"
if [ ! -x "$PY_GLIDE/bin/python" ]; then
    echo "creating $PY_GLIDE (python3 -m venv) and installing $PY_TEST_DEPS from PyPI"
    python3 -m venv "$PY_GLIDE"
fi
bounded 1200 "pip install of the Python test dependencies" \
    "$PY_GLIDE/bin/pip" install --quiet --disable-pip-version-check $PY_TEST_DEPS
# No build isolation: maturin builds with the workspace's target directory.
bounded 1800 "pip install ./python (maturin's build)" \
    env PATH="$PY_GLIDE/bin:$PATH" "$PY_GLIDE/bin/pip" install --quiet --disable-pip-version-check \
    --no-build-isolation --force-reinstall --no-deps ./python
# The release glide binary is the one `cargo test --workspace --release` built for the
# trainer's integration tests; a separate `cargo build -p glide-tools` would unify
# features differently and rebuild burn.
(cd python && bounded 1800 "the Python tests (pytest)" \
    env GLIDE_BIN="$TARGET_DIR/release/glide" "$PY_GLIDE/bin/python" -m pytest -q tests)

step "the pinned trajectory hashes in the debug profile too"
bounded 1800 "the debug-profile determinism test" cargo test -p glide-kernel --test determinism

step "the C header: ffi/include/glide.h must be what cbindgen generates from ffi/src/lib.rs"
if ! command -v cbindgen >/dev/null; then
    echo "installing cbindgen from crates.io (cargo install cbindgen --locked)"
    bounded 1800 "cargo install cbindgen" cargo install cbindgen --locked
fi
header=$(mktemp)
bounded 900 "cbindgen" cbindgen --quiet --config ffi/cbindgen.toml --crate glide-ffi --output "$header"
if ! diff -u ffi/include/glide.h "$header"; then
    echo "error: ffi/include/glide.h is stale; regenerate it: cbindgen --config ffi/cbindgen.toml --crate glide-ffi --output ffi/include/glide.h" >&2
    exit 1
fi
echo "the committed header is the generated one"

step "fuzzing the policy parser, the wire decoders and the C ABI, 15 s each (libFuzzer, stable Rust)"
if ! command -v cargo-fuzz >/dev/null; then
    echo "installing cargo-fuzz from crates.io (cargo install cargo-fuzz --locked)"
    bounded 1800 "cargo install cargo-fuzz" cargo install cargo-fuzz --locked
fi
for target in policy_parse wire_decode c_abi; do
    log=$(mktemp)
    # The build (minutes the first time) and the 15 s run, bounded together.
    if (cd fuzz && bounded 1800 "fuzz target $target" cargo fuzz run "$target" -s none -- -max_total_time=15) > "$log" 2>&1; then
        tail -n 2 "$log"
    else
        cat "$log"
        echo "error: fuzz target $target failed to build, found a crash or ran out of time (above)" >&2
        exit 1
    fi
done

step "building glide-kernel, glide-policy-runtime, glide-pilot and the glide-ffi staticlib for $TARGET"
bounded 1800 "the $TARGET build" \
    cargo build --release -p glide-kernel -p glide-policy-runtime -p glide-pilot -p glide-ffi --target "$TARGET"
if grep -rn "extern crate alloc" kernel/src policy-runtime/src pilot/src ffi/src; then
    echo "error: the no_std crates must not use alloc" >&2
    exit 1
fi
echo "kernel, runtime, pilot and the C ABI build for $TARGET without alloc"

step "aarch64 under qemu-aarch64: the NEON kernels (GEMM, runtime) against the portable ones, the kernel's pinned hashes"
arm64=(env CARGO_TARGET_AARCH64_UNKNOWN_LINUX_GNU_LINKER=aarch64-linux-gnu-gcc
    CARGO_TARGET_AARCH64_UNKNOWN_LINUX_GNU_RUNNER="qemu-aarch64 -L /usr/aarch64-linux-gnu"
    cargo test --release --target aarch64-unknown-linux-gnu)
bounded 1800 "cargo clippy for aarch64" cargo clippy --release --target aarch64-unknown-linux-gnu \
    -p glide-gemm -p glide-policy-runtime --all-targets --all-features -- -D warnings
log=$(mktemp)
(
    bounded 1800 "the aarch64 GEMM tests" "${arm64[@]}" -p glide-gemm -- --nocapture &&
    bounded 1800 "the aarch64 runtime tests" "${arm64[@]}" -p glide --test policy_runtime -- --nocapture &&
    bounded 900 "the aarch64 kernel hashes" "${arm64[@]}" -p glide-kernel --test determinism
) > "$log" 2>&1 || { cat "$log"; exit 1; }
grep -E 'compared|test result' "$log"
# The NEON kernels must have been compared, not skipped as absent.
for what in products epilogues 'with the portable kernel'; do
    if ! grep -E "$what.*compared.*\[Portable, Neon\]|compared $what.*\[Portable, Neon\]" "$log" >/dev/null; then
        echo "error: the aarch64 run did not compare the NEON kernels ($what)" >&2
        exit 1
    fi
done

step "all checks passed"
