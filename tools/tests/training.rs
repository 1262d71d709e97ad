//! The trainer: burn's loss against the plain formulas, export against burn's
//! forward pass, resume against an uninterrupted run, and a short training run
//! that must learn.

#[path = "../../learn/tests/common/mod.rs"]
mod common;

use common::pseudo;
use glide_kernel::spec::Value;
use glide_learn::checkpoint::Checkpoint;
use glide_learn::config::{Architecture, TeacherChoice, TeacherConfig, TrainConfig};
use glide_learn::engine::{Batch, EngineKind, LossConfig, Targets};
use glide_learn::error::TrainError;
use glide_learn::model::for_layout;
use glide_learn::ppo;
use glide_learn::run::{self, RunDir, TrainOptions};
use glide_learn::scenario::ScenarioConfig;
use glide_learn::train::Trainer;
use glide_policy_runtime::{ObsLayout, Policy};

fn small(architecture: Architecture) -> TrainConfig {
    let mut c = TrainConfig {
        name: architecture.name().into(),
        architecture,
        total_steps: 4 * 2 * 64,
        seed: 7,
        threads: 2,
        checkpoint_every: 1,
        ..TrainConfig::default()
    };
    c.scenario.set("uavs", Value::Int(2)).unwrap();
    c.scenario.set("mines", Value::Int(2)).unwrap();
    c.scenario.set("targets", Value::Int(2)).unwrap();
    c.ppo.num_envs = 2;
    c.ppo.num_steps = 64;
    c.ppo.minibatch_size = 32;
    c.ppo.update_epochs = 2;
    c.ppo.hidden = vec![32, 24];
    c
}

/// The paper mission's rules on `small`'s 2 UAVs, 2 mines and 2 targets.
fn mission_2_2_2() -> ScenarioConfig {
    let mut s = ScenarioConfig::preset("paper-mission").unwrap();
    for field in ["uavs", "mines", "targets"] {
        s.set(field, Value::Int(2)).unwrap();
    }
    s
}

/// A batch for the trainer's networks; UAV 1 of sample 0 is dead.
fn batch(t: &Trainer, rows: usize) -> Batch {
    common::batch(t.layout(), rows, |r, u| r == 0 && u == 1)
}

#[test]
fn exported_policies_match_both_engines_within_1e_5() {
    // Each architecture, and the mean-field set body without and with the
    // mission block (whose entities carry energies and the phase).
    let mut cases: Vec<_> = Architecture::ALL
        .into_iter()
        .map(|a| (a.to_string(), small(a)))
        .collect();
    for mission in [false, true] {
        let mut c = small(Architecture::Shared);
        c.actor_input = glide_learn::nets::InputChoice::Entities;
        c.ppo.encoder_width = 12;
        if mission {
            c.scenario = mission_2_2_2();
        }
        cases.push((format!("mean-field, mission {mission}"), c));
    }
    for (name, mut cfg) in cases {
        let architecture = cfg.architecture;
        cfg.ppo.init_log_std = -0.5;
        let mut t = Trainer::new(cfg).unwrap();
        t.update().unwrap(); // move the weights away from their initial values
        let b = batch(&t, 5);
        let mut burn = for_layout(t.layout().clone()).engine(EngineKind::Burn);
        let mut fused = for_layout(t.layout().clone()).engine(EngineKind::Fused);
        let burn = burn.means_of(t.params(), &b);
        let fused = fused.means_of(t.params(), &b);
        let bytes = t.policy_bytes(None);
        let policy = Policy::parse(&bytes).unwrap();
        let l = t.layout();
        let n = l.num_uavs;
        let mut worst = 0.0f32;
        for r in 0..5 {
            let mut mean = vec![0.0f32; 3 * n];
            if architecture == Architecture::Joint {
                let o = &b.global_obs[r * l.global_dim..(r + 1) * l.global_dim];
                policy
                    .actor_for_uav(0)
                    .unwrap()
                    .mean(ObsLayout::Global, o, &mut mean)
                    .unwrap();
            } else {
                let local = common::local_views(l, 5);
                for i in 0..n {
                    let at = (r * n + i) * l.local_dim;
                    policy
                        .actor_for_uav(i)
                        .unwrap()
                        .mean(
                            policy.obs_layout(),
                            &local[at..at + l.local_dim],
                            &mut mean[3 * i..3 * i + 3],
                        )
                        .unwrap();
                }
            }
            for engine in [&burn, &fused] {
                for (a, b) in mean.iter().zip(&engine[r * 3 * n..(r + 1) * 3 * n]) {
                    assert!(!(a - b).is_nan(), "NaN");
                    worst = worst.max((a - b).abs());
                }
            }
        }
        println!("{name}: max |runtime - engine| = {worst:e}");
        assert!(worst < 1e-5, "{name}: {worst}");
    }
}

#[test]
fn both_engines_losses_match_the_plain_formulas() {
    for kind in [EngineKind::Burn, EngineKind::Fused] {
        loss_matches_the_plain_formulas(kind);
    }
}

fn loss_matches_the_plain_formulas(kind: EngineKind) {
    let t = Trainer::new(small(Architecture::PerUav)).unwrap();
    let b = batch(&t, 6);
    let l = t.layout();
    let n3 = 3 * l.num_uavs;
    let mut engine = for_layout(l.clone()).engine(kind);
    let means = engine.means_of(t.params(), &b);
    let values = engine.values_of(t.params(), &b.global_obs);
    let log_std = &t.params()[l.log_std..l.log_std + n3];
    let targets = Targets {
        old_log_prob: pseudo(6, 4).iter().map(|x| x - 5.0).collect(),
        old_value: values
            .iter()
            .zip(pseudo(6, 5))
            .map(|(v, d)| v + 0.5 * d)
            .collect(),
        advantage: pseudo(6, 6),
        ret: pseudo(6, 7),
        teacher_action: pseudo(6 * n3, 8),
        teacher_weight: pseudo(6 * n3, 9).iter().map(|x| 2.0 + x).collect(),
    };
    let cfg = LossConfig {
        clip: 0.2,
        clip_value: true,
        ent_coef: 0.01,
        vf_coef: 0.5,
        per_uav_ratio: false,
        teacher_coef: 0.7,
        exact_value_clip: true,
    };
    let mut grad = vec![0.0; l.len];
    let stats = engine.loss_and_grad(t.params(), &b, &targets, &cfg, &mut grad);
    let (mut pg, mut vl, mut ent, mut teach) = (0.0, 0.0, 0.0, 0.0);
    for r in 0..6 {
        let mut logp = 0.0;
        for k in 0..n3 {
            if b.mask[r * n3 + k] > 0.0 {
                logp += ppo::gaussian_log_prob(
                    b.actions[r * n3 + k] as f64,
                    means[r * n3 + k] as f64,
                    log_std[k] as f64,
                );
                ent += ppo::gaussian_entropy(log_std[k] as f64);
                let d = means[r * n3 + k] as f64 - targets.teacher_action[r * n3 + k] as f64;
                teach += 0.5 * targets.teacher_weight[r * n3 + k] as f64 * d * d;
            }
        }
        let ratio = (logp - targets.old_log_prob[r] as f64).exp();
        pg += ppo::clipped_surrogate(targets.advantage[r] as f64, ratio, 0.2);
        vl += ppo::clipped_value_loss(
            values[r] as f64,
            targets.old_value[r] as f64,
            targets.ret[r] as f64,
            0.2,
        );
    }
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-4 * (1.0 + b.abs());
    assert!(
        close(stats.policy_loss, pg / 6.0),
        "{} vs {}",
        stats.policy_loss,
        pg / 6.0
    );
    assert!(
        close(stats.value_loss, vl / 6.0),
        "{} vs {}",
        stats.value_loss,
        vl / 6.0
    );
    assert!(
        close(stats.entropy, ent / 6.0),
        "{} vs {}",
        stats.entropy,
        ent / 6.0
    );
    assert!(
        teach > 0.0 && close(stats.teacher_loss, teach / 6.0),
        "{} vs {}",
        stats.teacher_loss,
        teach / 6.0
    );
}

#[test]
fn resume_equals_uninterrupted_training() {
    let dir = std::env::temp_dir().join(format!("glide-resume-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    // Each architecture, and the set body on mixed fleets (1-2 UAVs, 0-2
    // mines, 1-2 targets; short episodes, so that the resume lands in
    // episodes of other counts than the first).
    let mut mixed = small(Architecture::Shared);
    mixed.name = "mixed".into();
    mixed.actor_input = glide_learn::nets::InputChoice::Entities;
    mixed.ppo.encoder_width = 8;
    mixed.scenario.set("max_steps", Value::Int(9)).unwrap();
    mixed.fleet = glide_learn::config::FleetConfig {
        min_uavs: Some(1),
        min_mines: Some(0),
        min_targets: Some(1),
    };
    let configs = Architecture::ALL.into_iter().map(small).chain([mixed]);
    for cfg in configs {
        let straight = dir.join("straight");
        let split = dir.join("split");
        let opts = |resume, max| TrainOptions {
            resume,
            overwrite: false,
            progress: false,
            max_updates: max,
        };
        run::train(cfg.clone(), &straight, opts(false, None)).unwrap();
        run::train(cfg.clone(), &split, opts(false, Some(2))).unwrap();
        // A fresh start over an existing run is refused, not overwritten.
        let err = run::train(cfg.clone(), &split, opts(false, None)).unwrap_err();
        assert!(matches!(err, TrainError::Run { .. }), "{err}");
        assert!(err.to_string().contains("--resume"), "{err}");
        // Threads do not change the result.
        let mut more_threads = cfg.clone();
        more_threads.threads = 1;
        run::train(more_threads, &split, opts(true, None)).unwrap();
        let a = RunDir::new(&straight, &cfg.name);
        let b = RunDir::new(&split, &cfg.name);
        assert_eq!(
            common::rows_without_timing(&a.metrics()),
            common::rows_without_timing(&b.metrics())
        );
        assert_eq!(common::rows_without_timing(&a.metrics()).len(), 1 + 4);
        // The same state, bit for bit (the configurations differ in `threads` only).
        let ca = Checkpoint::load(&a.checkpoint()).unwrap();
        let cb = Checkpoint::load(&b.checkpoint()).unwrap();
        assert!(
            ca.params == cb.params && ca.adam == cb.adam,
            "parameters differ"
        );
        assert!(
            ca.envs == cb.envs && ca.reward_rms == cb.reward_rms,
            "environments differ"
        );
        assert!(
            std::fs::read(a.policy()).unwrap() == std::fs::read(b.policy()).unwrap(),
            "policies differ"
        );
    }
    // An unreadable checkpoint is a clear error.
    let cfg = small(Architecture::Joint);
    let run = RunDir::new(&dir.join("split"), &cfg.name);
    std::fs::write(run.checkpoint(), b"garbage").unwrap();
    let err = run::train(
        cfg,
        &dir.join("split"),
        TrainOptions {
            resume: true,
            overwrite: false,
            progress: false,
            max_updates: None,
        },
    )
    .unwrap_err();
    assert!(
        matches!(&err, TrainError::Checkpoint { path: Some(p), .. } if *p == run.checkpoint()),
        "{err}"
    );
    assert!(err.to_string().contains("not a glide checkpoint"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A run written by the first version of `metrics.csv` (20 columns,
/// `mines_destroyed` and `mines_found` in its header) resumes: its header
/// renamed in place, its rows padded with empty cells for the later columns.
#[test]
fn a_run_with_the_former_metrics_header_resumes() {
    use glide_learn::metrics;
    let dir = std::env::temp_dir().join(format!("glide-header-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let cfg = small(Architecture::PerUav);
    let opts = |resume, max| TrainOptions {
        resume,
        overwrite: false,
        progress: false,
        max_updates: max,
    };
    run::train(cfg.clone(), &dir, opts(false, Some(2))).unwrap();
    let path = RunDir::new(&dir, &cfg.name).metrics();
    let text = std::fs::read_to_string(&path).unwrap();
    // The first version's header and its 20 columns (rows cut to them).
    let v1: Vec<String> = text
        .lines()
        .enumerate()
        .map(|(i, l)| {
            let cells: Vec<&str> = l.split(',').take(20).collect();
            let row = cells.join(",");
            if i == 0 {
                row.replace(
                    "mines_triggered,mines_discovered",
                    "mines_destroyed,mines_found",
                )
            } else {
                row
            }
        })
        .collect();
    assert!(v1[0].contains("mines_destroyed,mines_found,"), "{}", v1[0]);
    std::fs::write(&path, v1.join("\n") + "\n").unwrap();
    run::train(cfg, &dir, opts(true, None)).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    assert_eq!(text.lines().next(), Some(metrics::csv_header().as_str()));
    assert_eq!(text.lines().count(), 1 + 4);
    let columns = metrics::CSV_COLUMNS.len();
    for (i, row) in text.lines().enumerate().skip(1) {
        let cells: Vec<&str> = row.split(',').collect();
        assert_eq!(cells.len(), columns, "{row}");
        // The kept rows' new cells are empty, the later rows' written.
        let new_cells = &cells[20..22];
        if i <= 2 {
            assert_eq!(new_cells, ["", ""], "row {i}");
            assert_eq!(cells[..20].join(","), v1[i]);
        } else {
            assert_eq!(new_cells, ["0", "0"], "row {i}: {row}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A run saved before `ppo.max_log_std` existed (its configuration, in
/// `config.toml` and in the checkpoint, without the field) trained unbounded
/// and resumes unbounded with `glide train --resume`, bit for bit like an
/// uninterrupted unbounded run; resuming it with a configuration that bounds
/// the noise is refused, naming the field.
#[test]
fn a_run_saved_before_max_log_std_resumes_unbounded() {
    let dir = std::env::temp_dir().join(format!("glide-old-std-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut cfg = small(Architecture::Shared);
    cfg.ppo.max_log_std = f64::INFINITY;
    let opts = |resume, max| TrainOptions {
        resume,
        overwrite: false,
        progress: false,
        max_updates: max,
    };
    let whole = dir.join("whole");
    run::train(cfg.clone(), &whole, opts(false, None)).unwrap();
    let old = dir.join("old");
    run::train(cfg.clone(), &old, opts(false, Some(2))).unwrap();
    let run = RunDir::new(&old, &cfg.name);
    let strip = |text: &str| {
        let stripped = text.replace("max_log_std = inf\n", "");
        assert_ne!(stripped, text);
        stripped
    };
    let mut ckpt = Checkpoint::load(&run.checkpoint()).unwrap();
    ckpt.config_toml = strip(&ckpt.config_toml);
    ckpt.save(&run.checkpoint()).unwrap();
    let text = std::fs::read_to_string(run.config()).unwrap();
    std::fs::write(run.config(), strip(&text)).unwrap();

    let glide = |extra: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_glide"))
            .args([
                "train",
                "--name",
                &cfg.name,
                "--resume",
                "--quiet",
                "--runs-dir",
            ])
            .arg(&old)
            .args(extra)
            .output()
            .unwrap()
    };
    let bounded = dir.join("bounded.toml");
    let mut c = cfg.clone();
    c.ppo.max_log_std = 0.0;
    std::fs::write(&bounded, c.to_toml()).unwrap();
    let refused = glide(&["--config", bounded.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(!refused.status.success(), "{stderr}");
    assert!(
        stderr.contains("ppo.max_log_std (inf in the checkpoint, 0.0 here)"),
        "{stderr}"
    );
    let resumed = glide(&[]);
    assert!(
        resumed.status.success(),
        "{}",
        String::from_utf8_lossy(&resumed.stderr)
    );
    let whole = RunDir::new(&whole, &cfg.name);
    assert_eq!(
        std::fs::read(run.policy()).unwrap(),
        std::fs::read(whole.policy()).unwrap()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The main job does not continue a run that an earlier glide trained with
/// other settings (here, the unbounded log stds): it names the field and
/// says what to do, and leaves the run as it was.
#[test]
fn the_main_job_refuses_a_run_of_other_defaults() {
    let dir = std::env::temp_dir().join(format!("glide-old-main-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut cfg = glide_tools::job::main_job_config(Some(3072)).unwrap();
    cfg.ppo.max_log_std = f64::INFINITY;
    let opts = TrainOptions {
        resume: false,
        overwrite: false,
        progress: false,
        max_updates: None,
    };
    run::train(cfg.clone(), &dir, opts).unwrap();
    let checkpoint = RunDir::new(&dir, &cfg.name).checkpoint();
    let before = std::fs::read(&checkpoint).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_glide"))
        .args([
            "run",
            "--total-steps",
            "3072",
            "--episodes",
            "1",
            "--runs-dir",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{stderr}");
    assert!(stderr.contains("other settings"), "{stderr}");
    assert!(stderr.contains("(ppo.max_log_std)"), "{stderr}");
    assert!(stderr.contains("--runs-dir"), "{stderr}");
    assert_eq!(std::fs::read(&checkpoint).unwrap(), before);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_short_run_learns() {
    for architecture in Architecture::ALL {
        let mut cfg = TrainConfig {
            name: "learn".into(),
            architecture,
            total_steps: 20 * 3072,
            seed: 3,
            ..TrainConfig::default()
        };
        cfg.scenario.set("uavs", Value::Int(1)).unwrap();
        cfg.scenario.set("mines", Value::Int(0)).unwrap();
        cfg.scenario.set("targets", Value::Int(1)).unwrap();
        let mut t = Trainer::new(cfg).unwrap();
        let mut returns = Vec::new();
        while !t.finished() {
            let row = t.update().unwrap();
            if row.episodes.episodes > 0 {
                returns.push(row.episodes.episode_return);
            }
        }
        let first = returns[..3].iter().sum::<f64>() / 3.0;
        let last = returns[returns.len() - 3..].iter().sum::<f64>() / 3.0;
        println!("{architecture}: mean return {first:.1} -> {last:.1}");
        assert!(last > first + 100.0, "{architecture}: {first} -> {last}");
    }
}

/// A configured teacher reaches the update with its decaying weight, and
/// once the weight has decayed the planner is no longer asked (that the term
/// clones the teacher is `engines::the_teacher_term_alone_clones_the_teacher`;
/// that it labels the learner's states, the rollout's unit test).
#[test]
fn the_teacher_weight_reaches_training_and_decays() {
    for architecture in Architecture::ALL {
        let mut cfg = small(architecture);
        cfg.scenario = mission_2_2_2();
        cfg.total_steps = 6 * 2 * 64;
        cfg.ppo.init_log_std = -1.5;
        cfg.teacher = TeacherConfig {
            policy: TeacherChoice::Planner,
            coef: 5.0,
            decay_steps: 4 * 2 * 64,
            ..TeacherConfig::default()
        };
        let mut t = Trainer::new(cfg).unwrap();
        let mut rows = Vec::new();
        while !t.finished() {
            rows.push(t.update().unwrap());
        }
        let seen: Vec<(f64, f64)> = rows
            .iter()
            .map(|r| (r.teacher_coef, r.teacher_loss))
            .collect();
        println!("{architecture}: (weight, teacher loss) by update {seen:.3?}");
        for (u, r) in rows.iter().enumerate() {
            let weight = 5.0 * (1.0 - u as f64 / 4.0).max(0.0);
            assert_eq!(r.teacher_coef, weight, "{architecture}: update {u}");
            if weight == 0.0 {
                assert_eq!(r.teacher_loss, 0.0);
            } else if r.live_uav_steps > 0 {
                assert!(r.teacher_loss > 0.0, "{architecture}: update {u}");
            }
        }
        assert!(rows[0].live_uav_steps > 0);
    }
}

/// A run's name names its directory and nothing else: two runs that differ
/// only in it train the same parameters, bit for bit.
#[test]
fn the_run_name_does_not_enter_training() {
    let params = |name: &str| {
        let cfg = TrainConfig {
            name: name.into(),
            ..small(Architecture::Shared)
        };
        let mut t = Trainer::new(cfg).unwrap();
        t.update().unwrap();
        t.params().iter().map(|x| x.to_bits()).collect::<Vec<u32>>()
    };
    assert_eq!(params("dglide-25m-cap-s1"), params("dglide-25m-s1"));
}

/// `max_log_std` bounds the action noise: with an entropy bonus large
/// enough to push every std up, the log stds end above the bound without it
/// and at most at the bound (some exactly on it) with it.
#[test]
fn max_log_std_bounds_the_noise() {
    let log_stds = |max_log_std| {
        let mut cfg = small(Architecture::Shared);
        cfg.ppo.ent_coef = 1.0;
        cfg.ppo.max_log_std = max_log_std;
        let mut t = Trainer::new(cfg).unwrap();
        while !t.finished() {
            t.update().unwrap();
        }
        let l = t.layout();
        t.params()[l.log_std..l.log_std + 3 * l.num_uavs].to_vec()
    };
    let free = log_stds(f64::INFINITY);
    assert!(free.iter().all(|&x| x > 0.0), "unbounded: {free:?}");
    let bounded = log_stds(0.0);
    assert!(bounded.iter().all(|&x| x <= 0.0), "bounded: {bounded:?}");
    assert!(bounded.contains(&0.0), "bounded: {bounded:?}");
}

/// FNV-1a over bytes.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    })
}

/// The fused engine's promise at the level of a whole run: a short training
/// run of each architecture lands on the same policy bytes with every kernel
/// (AVX-512, AVX2, portable) and thread count. The hashes (of the policy
/// file's layers, so that a header format change leaves them alone; re-pinned
/// for format version 2 after checking that the version 1 files of the same
/// weights hash as pinned before) were recorded once; a deliberate change of
/// the training arithmetic must update them (and say so).
#[test]
fn fused_training_runs_have_pinned_bits() {
    use glide_learn::engine::gemm::Isa;
    // Engine version 1 for the MLPs (pinned before version 2 existed), the
    // mean-field set body (pinned when it was added) on version 2.
    let pinned = [
        (Architecture::Joint, false, 0xbcca_c8be_47fe_8a0a),
        (Architecture::PerUav, false, 0x60f4_4a68_b2f6_4393),
        (Architecture::Shared, false, 0x3cbf_3ec6_618f_e559),
        (Architecture::Shared, true, 0xb89e_b90b_4ded_0746),
    ];
    let mut wrong = Vec::new();
    for (architecture, set, want) in pinned {
        // Every option that changes the arithmetic set explicitly, so that a
        // change of defaults leaves these hashes alone.
        let mut cfg = small(architecture);
        cfg.ppo.ratio = glide_learn::config::RatioScope::PerUav;
        cfg.ppo.normalize_value = true;
        cfg.ppo.anneal_lr = false;
        cfg.ppo.max_log_std = f64::INFINITY;
        cfg.engine_version = 1;
        if set {
            cfg.actor_input = glide_learn::nets::InputChoice::Entities;
            cfg.ppo.encoder_width = 16;
            cfg.scenario = mission_2_2_2();
            cfg.engine_version = 2;
        }
        let architecture = if set {
            "mean-field".to_string()
        } else {
            architecture.to_string()
        };
        for (isa, threads) in [
            (Isa::Avx512, 2),
            (Isa::Avx2, 1),
            (Isa::Neon, 2),
            (Isa::Portable, 3),
        ] {
            // Whether the CPU has it, asked of the CPU: a set it has must run.
            let has = match isa {
                Isa::Portable => true,
                #[cfg(target_arch = "x86_64")]
                Isa::Avx2 => is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma"),
                #[cfg(target_arch = "x86_64")]
                Isa::Avx512 => is_x86_feature_detected!("avx512f"),
                #[cfg(target_arch = "aarch64")]
                Isa::Neon => std::arch::is_aarch64_feature_detected!("neon"),
                #[allow(unreachable_patterns)]
                _ => false,
            };
            if !has {
                println!("{architecture} {isa:?}: not on this CPU, not compared");
                continue;
            }
            let cfg = TrainConfig {
                threads,
                ..cfg.clone()
            };
            let engine = Box::new(cfg.model().fused(isa).unwrap());
            let mut t = Trainer::with_engine(cfg, engine).unwrap();
            while !t.finished() {
                t.update().unwrap();
            }
            // The layers' bytes: the weights as trained, whatever the header's format.
            let bytes = t.policy_bytes(None);
            let body = glide_policy_runtime::format::parse_header(&bytes)
                .unwrap()
                .body_offset;
            let got = fnv1a(&bytes[body..bytes.len() - 4]);
            println!("{architecture} {isa:?} {threads} threads: policy hash {got:#018x}");
            if got != want {
                wrong.push(format!(
                    "{architecture} {isa:?}: {got:#018x}, pinned {want:#018x}"
                ));
            }
        }
    }
    assert!(
        wrong.is_empty(),
        "the training arithmetic changed: {wrong:?}"
    );
}

/// `glide export --precision int8` writes the int8 files beside the f32
/// ones (which it leaves alone), one per UAV for separate actors, and
/// `glide eval` flies them.
#[test]
fn glide_export_writes_int8_files_beside_the_f32_ones() {
    use glide_policy_runtime::Precision;
    let glide = env!("CARGO_BIN_EXE_glide");
    let runs = std::env::temp_dir().join(format!("glide-int8-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&runs);
    let mut cfg = small(Architecture::PerUav);
    cfg.total_steps = 2 * 64;
    let opts = TrainOptions {
        resume: false,
        overwrite: false,
        progress: false,
        max_updates: None,
    };
    run::train(cfg.clone(), &runs, opts).unwrap();
    let dir = RunDir::new(&runs, &cfg.name);
    let f32_before = std::fs::read(dir.policy()).unwrap();
    let out = std::process::Command::new(glide)
        .arg("export")
        .arg(&dir.dir)
        .args(["--precision", "int8"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(std::fs::read(dir.policy()).unwrap(), f32_before);
    let f32_policy = Policy::parse(&f32_before).unwrap();
    for path in [
        dir.int8_policy(),
        dir.int8_uav_policy(0),
        dir.int8_uav_policy(1),
    ] {
        let bytes = std::fs::read(&path).unwrap();
        let p = Policy::parse(&bytes).unwrap();
        assert_eq!(p.header().precision, Precision::Int8, "{}", path.display());
        assert_eq!(p.header().obs_dim, f32_policy.header().obs_dim);
    }
    let eval = std::process::Command::new(glide)
        .args(["eval", "--episodes", "2", "--policy"])
        .arg(dir.int8_policy())
        .arg("--run")
        .arg(&dir.dir)
        .output()
        .unwrap();
    assert!(
        eval.status.success(),
        "{}",
        String::from_utf8_lossy(&eval.stderr)
    );
    let bad = std::process::Command::new(glide)
        .arg("export")
        .arg(&dir.dir)
        .args(["--precision", "int4"])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2), "a usage error, not a panic");
    let _ = std::fs::remove_dir_all(&runs);
}

/// The link model reaches the rollouts: a D-GLIDE run over lossy, delayed
/// links trains other bits than over perfect ones, the same bits twice, and a
/// paper-mission run trains on the mission block (its policy reads layout 4).
#[test]
fn links_and_mission_rules_reach_training() {
    let train = |cfg: TrainConfig| {
        let mut t = Trainer::new(cfg).unwrap();
        while !t.finished() {
            t.update().unwrap();
        }
        t.policy_bytes(None)
    };
    let perfect = small(Architecture::Shared);
    let mut lossy = perfect.clone();
    lossy
        .scenario
        .set("report_drop_probability", Value::Real(0.3))
        .unwrap();
    lossy
        .scenario
        .set("broadcast_delay_steps", Value::Int(2))
        .unwrap();
    let (a, b) = (train(perfect.clone()), train(lossy.clone()));
    assert_ne!(fnv1a(&a), fnv1a(&b));
    assert_eq!(fnv1a(&b), fnv1a(&train(lossy)));

    let mut mission = perfect;
    mission.scenario = mission_2_2_2();
    let bytes = train(mission);
    let p = glide_policy_runtime::Policy::parse(&bytes).unwrap();
    assert_eq!(
        p.obs_layout(),
        glide_policy_runtime::ObsLayout::LocalViewMission
    );
    assert_eq!(
        p.obs_dim(),
        glide_kernel::comm::local_obs_dim(2, 2, 2) + 5 * 2 + 1
    );
}

/// The shaping reaches the learner and only the learner: the first
/// update's rollout, flown before any learning, reports the same episodes
/// (the kernel's reward) with and without it, and the update after it
/// moves the parameters differently.
#[test]
fn shaping_changes_what_the_learner_sees_not_the_metrics() {
    use glide_learn::config::{PotentialChoice, ShapingConfig};
    let mut cfg = small(Architecture::Shared);
    cfg.scenario = mission_2_2_2();
    cfg.scenario.set("max_steps", Value::Int(20)).unwrap();
    let mut shaped = cfg.clone();
    shaped.shaping = ShapingConfig {
        potential: PotentialChoice::Progress,
        coef: 5.0,
    };
    let (mut plain, mut taught) = (Trainer::new(cfg).unwrap(), Trainer::new(shaped).unwrap());
    let (a, b) = (plain.update().unwrap(), taught.update().unwrap());
    assert!(
        a.episodes.episodes > 0,
        "no episode ended in the first rollout"
    );
    assert_eq!(a.episodes, b.episodes);
    assert_ne!(plain.params(), taught.params());
}

/// The main job trains the published configuration it names, seed 1.
#[test]
fn the_main_job_trains_the_published_taught_configuration() {
    let cfg = glide_tools::job::main_job_config(None).unwrap();
    cfg.validate().unwrap();
    let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../configs/dglide-scripted-teacher-floor-3m.toml");
    assert_eq!(cfg, glide_learn::config::load(&file).unwrap());
    assert_eq!((cfg.seed, cfg.total_steps), (1, 3_000_000));
    assert_eq!(cfg.teacher.policy, TeacherChoice::Scripted);
    let published = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../docs/results/paper-teacher/dglide-scripted-teacher-floor-3m-s1/config.toml");
    let mut saved = glide_learn::config::load_saved(&published).unwrap();
    // Neither enters training (`the_run_name_does_not_enter_training`,
    // `resume_equals_uninterrupted_training` on other thread counts).
    (saved.name, saved.threads) = (cfg.name.clone(), cfg.threads);
    assert_eq!(saved, cfg);
}

/// Redirected to a file or a pipe, `glide train` prints its progress as
/// lines on standard output (the bar would draw on the terminal and leave a
/// log silent until the end): at least the last update's, with the rate and
/// the time left.
#[test]
fn a_redirected_run_prints_its_progress_as_lines() {
    let dir = std::env::temp_dir().join(format!("glide-progress-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = TrainConfig {
        name: "progress".into(),
        total_steps: 2 * 3072,
        threads: 1,
        ..TrainConfig::default()
    };
    let config = dir.join("progress.toml");
    std::fs::write(&config, cfg.to_toml()).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_glide"))
        .args(["train", "--config"])
        .arg(&config)
        .arg("--runs-dir")
        .arg(&dir)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let line = stdout
        .lines()
        .find(|l| l.starts_with("update 2/2: 6144 of 6144 steps (100%), "))
        .unwrap_or_else(|| panic!("no progress line for the last update:\n{stdout}"));
    assert!(line.contains(" steps/s, 0s left"), "{line}");
    let _ = std::fs::remove_dir_all(&dir);
}
