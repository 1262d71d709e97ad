//! The configuration files in configs/ say what the docs say they are.

use std::path::{Path, PathBuf};

use glide_learn::config::{Architecture, TrainConfig};

fn configs() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs")
}

fn load(path: &Path) -> TrainConfig {
    let text = std::fs::read_to_string(path).unwrap();
    let cfg = TrainConfig::from_toml(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    cfg.validate()
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    cfg
}

#[test]
fn every_config_file_parses_and_validates() {
    let mut n = 0;
    for dir in [
        configs(),
        configs().join("ablations"),
        configs().join("mission"),
        configs().join("mission/teacher"),
    ] {
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "toml") {
                load(&path);
                // Each says the arithmetic its runs trained with, but the two
                // files that are the defaults (docs/training.md, "Engine versions").
                let name = path.file_name().unwrap().to_string_lossy();
                let text = std::fs::read_to_string(&path).unwrap();
                let defaults = ["dglide-paper.toml", "cglide-paper.toml"].contains(&&*name);
                assert_eq!(
                    text.contains("\nengine_version = "),
                    !defaults,
                    "{}",
                    path.display()
                );
                n += 1;
            }
        }
    }
    assert!(n >= 10, "only {n} config files");
}

/// Every published result's `config.toml` still loads, so that its command
/// in docs/ reproduces it, and says everything it trained with: read as a
/// file the user wrote (today's defaults where a field is absent) it is what
/// it is read as saved (the defaults of its time), so that `glide train
/// --config` of it trains what it trained.
#[test]
fn every_published_config_parses_and_validates() {
    fn walk(dir: &Path, n: &mut usize) {
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                walk(&path, n);
            } else if path.file_name().is_some_and(|f| f == "config.toml") {
                let written = load(&path);
                let text = std::fs::read_to_string(&path).unwrap();
                let saved = TrainConfig::from_saved_toml(&text).unwrap();
                assert_eq!(written, saved, "{}", path.display());
                *n += 1;
            }
        }
    }
    let mut n = 0;
    walk(&configs().join("../docs/results"), &mut n);
    assert!(n >= 2, "only {n} published configs");
}

#[test]
fn the_named_configs_are_the_defaults() {
    let d = TrainConfig::default();
    assert_eq!(load(&configs().join("dglide-paper.toml")), d);
    let c = load(&configs().join("cglide-paper.toml"));
    assert_eq!(
        c,
        TrainConfig {
            name: "cglide-paper".into(),
            architecture: Architecture::Joint,
            ..d.clone()
        }
    );
    for (file, architecture) in [
        ("dglide-25m.toml", d.architecture),
        ("cglide-25m.toml", Architecture::Joint),
    ] {
        let r = load(&configs().join(file));
        // Published runs: trained with engine version 1.
        let want = TrainConfig {
            name: file.trim_end_matches(".toml").into(),
            architecture,
            total_steps: 25_000_000,
            engine_version: 1,
            ..d.clone()
        };
        assert_eq!(r, want, "{file}");
    }
    // The first 25M-step D-GLIDE runs: the defaults but with unbounded
    // log stds.
    let mut free = load(&configs().join("dglide-25m-unbounded.toml"));
    assert_eq!(free.ppo.max_log_std, f64::INFINITY);
    free.ppo.max_log_std = d.ppo.max_log_std;
    free.name = "dglide-25m".into();
    assert_eq!(free, load(&configs().join("dglide-25m.toml")));
    // The reference code's settings: the defaults but an actor per UAV, a
    // constant learning rate, unbounded log stds and the former 7M steps.
    let mut reference = load(&configs().join("dglide-reference.toml"));
    assert!(!reference.ppo.anneal_lr);
    assert_eq!(reference.ppo.max_log_std, f64::INFINITY);
    reference.ppo.max_log_std = d.ppo.max_log_std;
    assert_eq!(reference.architecture, Architecture::PerUav);
    reference.ppo.anneal_lr = d.ppo.anneal_lr;
    reference.architecture = d.architecture;
    assert_eq!(reference.total_steps, 7_000_000);
    reference.total_steps = d.total_steps;
    reference.name = d.name.clone();
    assert_eq!(reference.engine_version, 1);
    reference.engine_version = d.engine_version;
    assert_eq!(reference, d);
}

#[test]
fn each_ablation_changes_one_thing_from_its_baseline() {
    let base = load(&configs().join("ablations/baseline.toml"));
    let reference = load(&configs().join("dglide-reference.toml"));
    assert_eq!(
        TrainConfig {
            name: reference.name.clone(),
            total_steps: reference.total_steps,
            ..base.clone()
        },
        reference,
        "the ablations start from the reference code's settings"
    );
    for entry in std::fs::read_dir(configs().join("ablations")).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_stem().unwrap().to_string_lossy().into_owned();
        let cfg = load(&path);
        assert_eq!(cfg.name, format!("abl-{name}"));
        let diff = TrainConfig {
            name: base.name.clone(),
            ..cfg
        }
        .differences(&base);
        let want = if name == "baseline" { 0 } else { 1 };
        assert_eq!(diff.len(), want, "{name}: {diff:?}");
    }
}

#[test]
fn the_documented_defaults_are_the_defaults() {
    let doc = std::fs::read_to_string(configs().join("../docs/training.md")).unwrap();
    let block = doc
        .split("```toml\n")
        .nth(1)
        .and_then(|b| b.split("```").next())
        .expect("docs/training.md has a toml block");
    assert_eq!(
        TrainConfig::from_toml(block).unwrap(),
        TrainConfig::default()
    );
    // Every field is written out, not left to its default.
    fn keys(at: &str, t: &toml::Table, out: &mut Vec<String>) {
        for (k, v) in t {
            let path = format!("{at}{k}");
            match v {
                toml::Value::Table(t) => keys(&format!("{path}."), t, out),
                _ => out.push(path),
            }
        }
    }
    let (mut documented, mut all) = (Vec::new(), Vec::new());
    keys("", &block.parse().unwrap(), &mut documented);
    keys(
        "",
        &TrainConfig::default().to_toml().parse().unwrap(),
        &mut all,
    );
    // The scenario's fields are the specification's, whose table in
    // docs/scenario.md kernel/tests/scenario_doc.rs checks; here only the preset.
    let missing: Vec<_> = all
        .iter()
        .filter(|k| !documented.contains(k))
        .filter(|k| !k.starts_with("scenario.") || *k == "scenario.preset")
        .collect();
    assert!(missing.is_empty(), "not in docs/training.md: {missing:?}");
}

/// The sweep files are the paper's sweep: 16 settings (1-6 of each count,
/// the others at 4) for C-GLIDE and D-GLIDE, and differ only in name, budget
/// and the 1M sweep's unbounded log stds (it ran before they were bounded).
#[test]
fn the_sweep_files_are_the_papers_32_runs() {
    use glide_tools::sweep::SweepSpec;
    let load = |name: &str| SweepSpec::load(&configs().join("sweeps").join(name)).unwrap();
    let (full, reduced) = (load("paper.toml"), load("paper-1m.toml"));
    for (spec, steps) in [(&full, 25_000_000), (&reduced, 1_000_000)] {
        let runs = spec.runs().unwrap();
        assert_eq!(runs.len(), 32);
        let settings: Vec<_> = runs
            .iter()
            .map(|r| r.config.scenario.scenario())
            .map(|s| (s.num_uavs, s.num_mines, s.num_targets))
            .collect();
        for n in 1..=6 {
            for point in [(n, 4, 4), (4, n, 4), (4, 4, n)] {
                assert!(settings.contains(&point), "{point:?}");
            }
        }
        assert!(runs.iter().all(|r| r.config.total_steps == steps));
        let archs: Vec<_> = runs.iter().map(|r| r.config.architecture).collect();
        assert_eq!(
            archs.iter().filter(|&&a| a == Architecture::Joint).count(),
            16
        );
        assert_eq!(
            archs.iter().filter(|&&a| a == Architecture::Shared).count(),
            16
        );
    }
    let mut same = reduced.clone();
    same.name = full.name.clone();
    same.total_steps = full.total_steps;
    assert_eq!(same.base.ppo.max_log_std, f64::INFINITY);
    same.base.ppo.max_log_std = full.base.ppo.max_log_std;
    assert_eq!(same, full);
}
