//! Puts memory.x where the linker finds it, and rebuilds when an embedded
//! policy file changes.
use std::{env, fs, path::PathBuf};

fn main() {
    let out = PathBuf::from(env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    fs::copy("memory.x", out.join("memory.x")).expect("memory.x is readable");
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed=memory.x");
    for var in ["GLIDE_ONBOARD_POLICY", "GLIDE_ONBOARD_MISSION_POLICY"] {
        println!("cargo:rerun-if-env-changed={var}");
        match env::var(var) {
            Ok(path) => println!("cargo:rerun-if-changed={path}"),
            Err(_) => panic!(
                "set {var} to the policy file to embed; \
                 `cargo test --release --test onboard` in the repository root does it for you"
            ),
        }
    }
}
