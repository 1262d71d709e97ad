#!/usr/bin/env bash
# The whole glide test suite: formatting, lints, every test in release mode
# (the reference replay, determinism, properties, unit tests), and the
# no_std crates built for the Cortex-M4F target. Installs what it needs.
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

step "cargo fmt --check"
cargo fmt --all --check

step "cargo clippy (warnings are errors)"
cargo clippy --workspace --all-targets --release -- -D warnings

step "cargo test --workspace --release"
cargo test --workspace --release

step "building glide-kernel and glide-policy-runtime for $TARGET"
cargo build --release -p glide-kernel -p glide-policy-runtime --target "$TARGET"
if grep -rn "extern crate alloc" kernel/src policy-runtime/src; then
    echo "error: the no_std crates must not use alloc" >&2
    exit 1
fi
echo "kernel and runtime build for $TARGET without alloc"

step "all checks passed"
