//! `GLIDE_ISA`: a valid instruction set runs (every one gives the same bits:
//! the same evaluation of a published D-GLIDE policy, its actors on the
//! runtime's kernels), an unknown name or one this CPU lacks is refused by
//! name before any work.

use std::process::{Command, Output};

fn eval(isa: &str) -> Output {
    let run = concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/results/dglide-5m");
    Command::new(env!("CARGO_BIN_EXE_glide"))
        .args(["eval", "--run", run, "--policy"])
        .arg(format!("{run}/policy.glpf"))
        .args(["--episodes", "20", "--seed", "1000000"])
        .env("GLIDE_ISA", isa)
        .output()
        .unwrap()
}

#[test]
fn glide_isa_is_used_when_valid_and_refused_by_name_otherwise() {
    let portable = eval("portable");
    assert!(portable.status.success(), "{portable:?}");
    let widest = eval("");
    assert!(widest.status.success(), "{widest:?}");
    assert_eq!(portable.stdout, widest.stdout, "the same evaluation");

    let bogus = eval("sse9");
    assert!(!bogus.status.success());
    let err = String::from_utf8_lossy(&bogus.stderr);
    assert!(
        err.contains("GLIDE_ISA=\"sse9\" is not an instruction set"),
        "{err}"
    );

    // An instruction set this CPU lacks: NEON on x86_64, AVX2 on aarch64.
    let absent = if cfg!(target_arch = "x86_64") {
        "neon"
    } else {
        "avx2"
    };
    let refused = eval(absent);
    assert!(!refused.status.success());
    let err = String::from_utf8_lossy(&refused.stderr);
    assert!(err.contains("GLIDE_ISA: this CPU does not have"), "{err}");
    println!("portable and the widest ran; sse9 and {absent} were refused");
}
