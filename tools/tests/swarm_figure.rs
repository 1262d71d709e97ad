//! `glide swarm-figure`: both figures from evaluation files, and a malformed
//! one named in the error.

use std::path::{Path, PathBuf};
use std::process::Command;

fn results() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/results")
}

fn swarm_figure(set: &Path, out: &Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_glide"))
        .arg("swarm-figure")
        .arg("--set")
        .arg(set)
        .arg("--sweep")
        .arg(results().join("sweep-paper-1m"))
        .arg("--mixed")
        .arg(results().join("swarm/cglide-mixed-8-s1"))
        .arg("--mixed")
        .arg(results().join("swarm/cglide-mixed-16-s1"))
        .arg("--baselines")
        .arg(results().join("swarm"))
        .arg("--out")
        .arg(out)
        .output()
        .unwrap()
}

#[test]
fn both_figures_are_drawn_and_a_bad_file_is_named() {
    let dir = std::env::temp_dir().join(format!("glide-swarm-figure-{}", std::process::id()));
    let run = dir.join("set-s1");
    std::fs::create_dir_all(&run).unwrap();
    // A set-policy run's evaluations: two published ones stand in for them.
    for tag in ["u4m4t4", "u8m8t8"] {
        let from = results().join(format!("swarm/baseline-scripted-{tag}.json"));
        std::fs::copy(from, run.join(format!("eval-{tag}.json"))).unwrap();
    }
    let out = dir.join("figures");
    let said = swarm_figure(&run, &out);
    assert!(
        said.status.success(),
        "{}",
        String::from_utf8_lossy(&said.stderr)
    );
    for name in ["fleet-sweep.png", "fleet-beyond.png"] {
        let png = std::fs::read(out.join(name)).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{name}");
        assert!(png.len() > 10_000, "{name}: {} bytes", png.len());
    }
    std::fs::write(run.join("eval-u4m4t1.json"), "not json").unwrap();
    let said = swarm_figure(&run, &out);
    assert_eq!(said.status.code(), Some(1));
    let err = String::from_utf8_lossy(&said.stderr);
    assert!(err.contains("eval-u4m4t1.json"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
