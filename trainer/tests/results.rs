//! The policies in docs/results still load and fit the scenario they were
//! trained on: a format change must come with regenerated results.

use std::path::Path;

use glide_kernel::World;
use glide_policy_runtime::Policy;
use glide_trainer::config::TrainConfig;
use glide_trainer::control::PolicyController;

/// The runs published at the top of docs/results (a policy and its
/// configuration) whose names `keep`, in name order.
fn published(keep: impl Fn(&str) -> bool) -> Vec<String> {
    let results = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/results");
    let mut runs: Vec<String> = std::fs::read_dir(results)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|d| d.join("policy.glpf").is_file() && d.join("config.toml").is_file())
        .map(|d| d.file_name().unwrap().to_string_lossy().into_owned())
        .filter(|name| keep(name))
        .collect();
    runs.sort();
    runs
}

#[test]
fn published_policies_load_and_fit_their_scenario() {
    let results = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/results");
    let runs = published(|_| true);
    assert!(runs.len() >= 6, "{runs:?}");
    for run in runs {
        let dir = results.join(&run);
        let cfg =
            TrainConfig::from_toml(&std::fs::read_to_string(dir.join("config.toml")).unwrap())
                .unwrap();
        let bytes = std::fs::read(dir.join("policy.glpf")).unwrap();
        let policy = Policy::parse(&bytes).unwrap_or_else(|e| panic!("{run}: {e}"));
        let world = World::seeded(cfg.scenario.scenario(), 1).unwrap();
        PolicyController::new(policy).check(&world).unwrap();
    }
    for uav in 0..4 {
        let bytes = std::fs::read(results.join(format!("dglide-5m/policy-uav{uav}.glpf"))).unwrap();
        let policy = Policy::parse(&bytes).unwrap();
        assert_eq!(policy.num_actors(), 1);
        assert!(policy.actor_for_uav(uav).is_ok());
    }
}

/// The published 25M-step evaluations are what `glide eval` computes from the
/// published policies now: every metric and interval, number for number.
#[test]
fn published_25m_evaluations_reproduce() {
    let results = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/results");
    let out_dir = std::env::temp_dir().join(format!("glide-results-{}", std::process::id()));
    std::fs::create_dir_all(&out_dir).unwrap();
    let runs = published(|name| name.contains("-25m-"));
    assert!(runs.len() >= 4, "{runs:?}");
    for run in runs {
        let dir = results.join(&run);
        let out = out_dir.join(format!("{run}.json"));
        let status = std::process::Command::new(env!("CARGO_BIN_EXE_glide"))
            .arg("eval")
            .arg("--policy")
            .arg(dir.join("policy.glpf"))
            .arg("--run")
            .arg(&dir)
            .args(["--episodes", "500", "--json"])
            .arg(&out)
            .stdout(std::process::Stdio::null())
            .status()
            .unwrap();
        assert!(status.success(), "{run}: glide eval failed");
        let parse = |p: &Path| -> serde_json::Value {
            let mut v: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
            v.as_object_mut().unwrap().remove("policy"); // the path it was given
            v
        };
        assert_eq!(parse(&out), parse(&dir.join("eval.json")), "{run}");
    }
    let _ = std::fs::remove_dir_all(&out_dir);
}
