//! The policies in docs/results still load and fit the scenario they were
//! trained on: a format change must come with regenerated results.

use std::ffi::OsString;
use std::path::{Path, PathBuf};

use glide_kernel::World;
use glide_learn::config::TrainConfig;
use glide_learn::control::PolicyController;
use glide_policy_runtime::Policy;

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
        let world = <World>::seeded(cfg.scenario.scenario(), 1).unwrap();
        PolicyController::new(policy).check(&world).unwrap();
    }
    for uav in 0..4 {
        let bytes = std::fs::read(results.join(format!("dglide-5m/policy-uav{uav}.glpf"))).unwrap();
        let policy = Policy::parse(&bytes).unwrap();
        assert_eq!(policy.num_actors(), 1);
        assert!(policy.actor_for_uav(uav).is_ok());
    }
}

/// How one published evaluation was made: the `glide eval` arguments but
/// `--episodes`, `--seed` and `--json`, which the file itself gives; `None`
/// for a file this does not know.
fn eval_args(results: &Path, json: &Path) -> Option<Vec<OsString>> {
    let dir = json.parent()?;
    let name = json.file_name()?.to_str()?;
    let with = |v: &[&str]| v.iter().map(OsString::from).collect::<Vec<_>>();
    if dir.join("policy.glpf").is_file() && dir.join("config.toml").is_file() {
        let mut args: Vec<OsString> = vec![
            "--run".into(),
            dir.into(),
            "--policy".into(),
            dir.join("policy.glpf").into(),
        ];
        if name == "eval.json" {
            return Some(args);
        }
        // zero-shot-<n>.json: the policy on the paper mission with n UAVs,
        // n mines and n targets (scripts/zero_shot.sh).
        if let Some(n) = name
            .strip_prefix("zero-shot-")
            .and_then(|t| t.strip_suffix(".json"))
        {
            let mut args = with(&["--preset", "paper-mission", "--policy"]);
            args.push(dir.join("policy.glpf").into());
            for flag in ["--uavs", "--mines", "--targets"] {
                args.extend(with(&[flag, n]));
            }
            return Some(args);
        }
        // eval-u<U>m<M>t<T>.json: the run's scenario with U UAVs, M mines and
        // T targets (scripts/swarm_eval.sh).
        if let Some(fleet) = fleet_args(name.strip_prefix("eval-")) {
            args.extend(fleet);
            return Some(args);
        }
        // The same actors with int8 weights (`glide export --precision int8`).
        if name == "eval-int8.json" {
            args[3] = dir.join("policy.int8.glpf").into();
            return Some(args);
        }
        // With int16 activations (`glide export --precision int8-act16`).
        if name == "eval-int8-act16.json" {
            args[3] = dir.join("policy.int8-act16.glpf").into();
            return Some(args);
        }
        // eval-drop<p>-delay<k>.json: both links at drop probability p and k steps of delay.
        args.extend(link_args(name.strip_prefix("eval-drop")?)?);
        return Some(args);
    }
    for p in ["scripted", "planner", "random"] {
        if dir == results
            && [format!("{p}-eval.json"), format!("{p}-eval-100.json")].contains(&name.to_string())
        {
            let mut args = with(&["--policy", p, "--run"]);
            args.push(results.join("dglide-25m-s1").into());
            return Some(args);
        }
        for mission in ["mission", "teacher"] {
            if dir == results.join(mission) && name == format!("baseline-{p}.json") {
                return Some(with(&["--policy", p, "--preset", "paper-mission"]));
            }
        }
        // baseline-<p>-zero-shot-<n>.json: the baseline on n UAVs, mines, targets.
        if dir == results.join("teacher")
            && let Some(n) = name
                .strip_prefix(&format!("baseline-{p}-zero-shot-"))
                .and_then(|t| t.strip_suffix(".json"))
        {
            let mut args = with(&["--policy", p, "--preset", "paper-mission"]);
            for flag in ["--uavs", "--mines", "--targets"] {
                args.extend(with(&[flag, n]));
            }
            return Some(args);
        }
        // baseline-<p>-u<U>m<M>t<T>.json: the baseline on that fleet of the
        // paper's scenario (scripts/swarm_eval.sh).
        if dir == results.join("swarm")
            && let Some(fleet) = fleet_args(name.strip_prefix(&format!("baseline-{p}-")))
        {
            let mut args = with(&["--policy", p, "--preset", "paper"]);
            args.extend(fleet);
            return Some(args);
        }
        // The planner over the failing link: baseline-<p>-drop<p>-delay<k>.json.
        if dir == results.join("teacher")
            && let Some(link) = name.strip_prefix(&format!("baseline-{p}-drop"))
        {
            let mut args = with(&["--policy", p, "--preset", "paper-mission"]);
            args.extend(link_args(link)?);
            return Some(args);
        }
    }
    None
}

/// The count flags of a file name's tail `u<U>m<M>t<T>.json`.
fn fleet_args(tail: Option<&str>) -> Option<Vec<OsString>> {
    let t = tail?.strip_suffix(".json")?.strip_prefix('u')?;
    let (u, t) = t.split_once('m')?;
    let (m, t) = t.split_once('t')?;
    let ok = |x: &str| !x.is_empty() && x.bytes().all(|b| b.is_ascii_digit());
    if !(ok(u) && ok(m) && ok(t)) {
        return None;
    }
    Some(
        [("--uavs", u), ("--mines", m), ("--targets", t)]
            .into_iter()
            .flat_map(|(f, v)| [OsString::from(f), OsString::from(v)])
            .collect(),
    )
}

/// The link flags of a file name's tail `<p>-delay<k>.json`: both links at
/// drop probability p and k steps of delay.
fn link_args(tail: &str) -> Option<Vec<OsString>> {
    let (drop, delay) = tail.strip_suffix(".json")?.split_once("-delay")?;
    Some(
        [
            "--report-drop",
            drop,
            "--broadcast-drop",
            drop,
            "--report-delay",
            delay,
            "--broadcast-delay",
            delay,
        ]
        .iter()
        .map(OsString::from)
        .collect(),
    )
}

fn json_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            json_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "json") {
            out.push(path);
        }
    }
}

/// Every published evaluation whose policy is published too is what `glide
/// eval` computes from it now, every metric and interval number for number
/// (but the `policy` path it was given): the runs' (C-GLIDE and D-GLIDE at
/// 5M and 25M steps, the mission runs over perfect and lossy links) and the
/// baselines', the int8 comparison's. The others are the ablations' and the
/// sweep's, whose policies are not committed.
#[test]
fn published_evaluations_reproduce() {
    let results = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../docs/results")
        .canonicalize()
        .unwrap();
    let mut files = Vec::new();
    json_files(&results, &mut files);
    files.sort();
    let without_policies = ["ablations", "sweep-paper-1m"].map(|d| results.join(d));
    let mut cases = Vec::new();
    // The larger fleets of scripts/zero_shot.sh and scripts/swarm_eval.sh
    // cost minutes over 500 episodes (the planner's A* for every UAV and step;
    // the scripted pilot and the set policies at 32 and 64 of each), so these
    // are rerun only with GLIDE_SLOW_RESULTS=1 (or by the scripts, after
    // removing them): the planner's beyond 16 UAVs and its zero-shot ones,
    // and everything else beyond 16 but the swarm runs' (issue 27's headline,
    // rerun at every size) and random play's.
    let slow = std::env::var_os("GLIDE_SLOW_RESULTS").is_some_and(|v| v == "1");
    let is_slow = |json: &Path, args: &[OsString]| {
        let uavs = args
            .iter()
            .position(|a| a == "--uavs")
            .and_then(|i| args.get(i + 1)?.to_str()?.parse::<usize>().ok());
        let name = json.file_name().and_then(|n| n.to_str()).unwrap_or("");
        let set_policy = json
            .strip_prefix(results.join("swarm"))
            .is_ok_and(|rel| rel.components().count() == 2 && name.starts_with("eval-"));
        let random = name.starts_with("baseline-random-"); // seconds at any size
        name.starts_with("baseline-planner-zero-shot-")
            || uavs.is_some_and(|u| u > 16 && !set_policy && !random)
    };
    for json in files {
        match eval_args(&results, &json) {
            Some(args) if is_slow(&json, &args) && !slow => {
                println!(
                    "{}: not rerun (GLIDE_SLOW_RESULTS=1 reruns it)",
                    json.display()
                )
            }
            Some(args) => cases.push((json, args)),
            None => assert!(
                without_policies.iter().any(|d| json.starts_with(d)),
                "{}: a published evaluation this test cannot rerun; say in eval_args how it was made",
                json.display()
            ),
        }
    }
    assert!(cases.len() >= 62, "only {} evaluations", cases.len());
    // GLIDE_RESULTS_REWRITE=1 writes each differing evaluation back (after a
    // deliberate change of what evaluation computes; the test still fails,
    // listing them, and `git diff docs/results` shows what changed).
    let rewrite = std::env::var_os("GLIDE_RESULTS_REWRITE").is_some_and(|v| v == "1");
    let out_dir = std::env::temp_dir().join(format!("glide-results-{}", std::process::id()));
    std::fs::create_dir_all(&out_dir).unwrap();
    let parse = |p: &Path| -> serde_json::Value {
        let mut v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
        v.as_object_mut().unwrap().remove("policy"); // the path it was given
        v
    };
    let rerun = |i: usize, (json, args): &(PathBuf, Vec<OsString>)| -> Option<String> {
        let published = parse(json);
        let out = out_dir.join(format!("{i}.json"));
        let started = std::time::Instant::now();
        let status = std::process::Command::new(env!("CARGO_BIN_EXE_glide"))
            .arg("eval")
            .args(args)
            .arg("--episodes")
            .arg(published["episodes"].to_string())
            .arg("--seed")
            .arg(published["seed"].to_string())
            .arg("--json")
            .arg(&out)
            .stdout(std::process::Stdio::null())
            .status()
            .unwrap();
        if !status.success() {
            return Some(format!("{}: glide eval {args:?} failed", json.display()));
        }
        // Which evaluations the suite's time goes to (--nocapture shows it).
        println!(
            "{:7.1} s  {}",
            started.elapsed().as_secs_f64(),
            json.strip_prefix(&results).unwrap_or(json).display()
        );
        let differs = parse(&out) != published;
        if differs && rewrite {
            // The fresh evaluation's own text (a parse and print could move a
            // number by an ulp), with the published `policy` path kept.
            let text = std::fs::read_to_string(&out).unwrap();
            let path_of = |t: &str| {
                let v: serde_json::Value = serde_json::from_str(t).unwrap();
                format!("\"policy\": {}", v["policy"])
            };
            let published_text = std::fs::read_to_string(json).unwrap();
            let (fresh, kept) = (path_of(&text), path_of(&published_text));
            assert_eq!(
                text.matches(&fresh).count(),
                1,
                "{}: one policy field",
                json.display()
            );
            std::fs::write(json, text.replace(&fresh, &kept)).unwrap();
        }
        differs.then(|| format!("{}: differs", json.display()))
    };
    // Two at a time: each evaluation runs on one core.
    let wrong: Vec<String> = std::thread::scope(|s| {
        let workers: Vec<_> = (0..2)
            .map(|w| {
                let (cases, rerun) = (&cases, &rerun);
                s.spawn(move || {
                    (w..cases.len())
                        .step_by(2)
                        .filter_map(|i| rerun(i, &cases[i]))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        workers
            .into_iter()
            .flat_map(|w| w.join().unwrap())
            .collect()
    });
    let _ = std::fs::remove_dir_all(&out_dir);
    assert!(wrong.is_empty(), "{wrong:#?}");
}

/// docs/onboard.md: "every int8 figure lies inside its f32 interval", for each
/// run of docs/results/int8/ (its policy files committed, both evaluations
/// rerun by `published_evaluations_reproduce`): every metric of the int8
/// evaluation, its mean inside the 95% interval of the f32 one's.
#[test]
fn int8_figures_lie_inside_their_f32_intervals() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/results/int8");
    let mut runs: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|d| d.join("eval-int8.json").is_file())
        .collect();
    runs.sort();
    assert_eq!(runs.len(), 2, "{runs:?}");
    let read = |p: PathBuf| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
    };
    for run in runs {
        assert!(run.join("policy.glpf").is_file() && run.join("policy.int8.glpf").is_file());
        let (f32s, int8) = (
            read(run.join("eval.json")),
            read(run.join("eval-int8.json")),
        );
        let mut compared = 0;
        for (metric, v) in int8.as_object().unwrap() {
            let (Some(mean), Some(ci)) = (v["mean"].as_f64(), f32s[metric]["ci95"].as_array())
            else {
                continue;
            };
            let (lo, hi) = (ci[0].as_f64().unwrap(), ci[1].as_f64().unwrap());
            assert!(
                (lo..=hi).contains(&mean),
                "{}: int8 {metric} {mean} outside the f32 interval [{lo}, {hi}]",
                run.display()
            );
            compared += 1;
        }
        assert!(compared >= 7, "{}: {compared} metrics", run.display());
    }
}
