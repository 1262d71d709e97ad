//! `GLIDE_ISA`: the instruction set it names is the one the update and the
//! rollout actors run (as `glide bench-train` reports), every one giving the
//! same bits (the same evaluation JSON of a published D-GLIDE policy, its
//! actors on the runtime's kernels); an unknown name or one this CPU lacks
//! is refused by name before any work.

use std::process::{Command, Output};

fn glide(isa: &str, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_glide"))
        .args(args)
        .env("GLIDE_ISA", isa)
        .output()
        .unwrap()
}

/// The evaluation JSON of 20 episodes of the published D-GLIDE run on `isa`.
fn eval_json(isa: &str) -> String {
    let run = concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/results/dglide-5m");
    let json = std::env::temp_dir().join(format!(
        "glide-isa-{}-{}.json",
        std::process::id(),
        if isa.is_empty() { "widest" } else { isa }
    ));
    let policy = format!("{run}/policy.glpf");
    let out = glide(
        isa,
        &[
            "eval",
            "--run",
            run,
            "--policy",
            &policy,
            "--episodes",
            "20",
            "--seed",
            "1000000",
            "--json",
        ]
        .into_iter()
        .chain(json.to_str())
        .collect::<Vec<_>>(),
    );
    assert!(out.status.success(), "{isa}: {out:?}");
    let text = std::fs::read_to_string(&json).unwrap();
    let _ = std::fs::remove_file(&json);
    // The path it was given is the only field that names the run's place.
    text.lines().filter(|l| !l.contains("\"policy\"")).collect()
}

/// Whether this CPU runs the AVX2 kernels (AVX2 and FMA).
fn has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

#[test]
fn glide_isa_is_used_when_valid_and_refused_by_name_otherwise() {
    // The set named is the set run, by the update's products and the actors.
    // AVX2 where the CPU has it (portable products make this bench minutes
    // long); on an AVX-512 CPU that is a narrower set than the default.
    let named = if has_avx2() { "avx2" } else { "portable" };
    let bench = glide(
        named,
        &[
            "bench-train",
            "--architecture",
            "dglide-shared",
            "--updates",
            "1",
            "--total-steps",
            "3072",
        ],
    );
    let said = String::from_utf8_lossy(&bench.stdout);
    assert!(bench.status.success(), "{bench:?}");
    assert!(
        said.contains(&format!(
            "instruction set {named} (update), {named} (rollout actors)"
        )),
        "{said}"
    );
    assert_eq!(eval_json("portable"), eval_json(""), "the same bits");

    let bogus = glide("sse9", &["eval", "--policy", "scripted", "--episodes", "1"]);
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
    let refused = glide(absent, &["eval", "--policy", "scripted", "--episodes", "1"]);
    assert!(!refused.status.success());
    let err = String::from_utf8_lossy(&refused.stderr);
    assert!(err.contains("GLIDE_ISA: this CPU does not have"), "{err}");
    println!(
        "bench-train ran {named}; portable matched the widest; sse9 and {absent} were refused"
    );
}
