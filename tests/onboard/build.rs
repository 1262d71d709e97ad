//! Puts memory.x where the linker finds it, and rebuilds when the embedded
//! policy file changes.
use std::{env, fs, path::PathBuf};

fn main() {
    let out = PathBuf::from(env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    fs::copy("memory.x", out.join("memory.x")).expect("memory.x is readable");
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed=memory.x");
    println!("cargo:rerun-if-env-changed=GLIDE_ONBOARD_POLICY");
    match env::var("GLIDE_ONBOARD_POLICY") {
        Ok(path) => println!("cargo:rerun-if-changed={path}"),
        Err(_) => panic!(
            "set GLIDE_ONBOARD_POLICY to the policy file to embed; \
             `cargo test --release --test onboard` in the repository root does it for you"
        ),
    }
}
