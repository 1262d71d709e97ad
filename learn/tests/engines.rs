//! The fused engine against burn's autodiff, on every model (each
//! architecture, the D-GLIDE ones with the egocentric input, and the
//! mean-field set body): values,
//! log-probabilities, the loss statistics and every gradient. And its own
//! promise: the same bits on every instruction set and thread count.

mod common;

use common::pseudo;
use glide_kernel::spec::Value;
use glide_learn::config::{Architecture, TrainConfig};
use glide_learn::engine::gemm::Isa;
use glide_learn::engine::{Batch, Engine, EngineKind, LossConfig, LossStats, Targets, loss};
use glide_learn::model::for_layout;
use glide_learn::nets::{InputChoice, NetLayout};

fn layout(architecture: Architecture, input: InputChoice) -> NetLayout {
    let mut c = TrainConfig::default();
    c.scenario.set("uavs", Value::Int(3)).unwrap();
    c.scenario.set("mines", Value::Int(2)).unwrap();
    c.scenario.set("targets", Value::Int(2)).unwrap();
    NetLayout::with_input(&c.scenario.scenario(), architecture, input, &[40, 36])
}

/// Every model: each architecture reading the observation, and the two
/// D-GLIDE ones with the egocentric input; named for the messages.
fn models() -> Vec<(String, NetLayout)> {
    let mut m: Vec<_> = Architecture::ALL
        .into_iter()
        .map(|a| (a.to_string(), layout(a, InputChoice::Observation)))
        .collect();
    for a in [Architecture::PerUav, Architecture::Shared] {
        m.push((
            format!("{a} egocentric"),
            layout(a, InputChoice::Egocentric),
        ));
    }
    m.push((
        "mean-field".into(),
        layout(Architecture::Shared, InputChoice::Entities),
    ));
    m
}

/// Parameters away from their initialization: random weights, log-stds around -0.5.
fn params(l: &NetLayout) -> Vec<f32> {
    let mut p: Vec<f32> = l
        .init(5, -0.5)
        .iter()
        .zip(pseudo(l.len, 9))
        .map(|(w, r)| w + 0.1 * r)
        .collect();
    for (k, ls) in p[l.log_std..l.log_std + 3 * l.num_uavs]
        .iter_mut()
        .enumerate()
    {
        *ls = -0.5 + 0.05 * k as f32;
    }
    p
}

/// A batch with a few dead UAVs.
fn batch(l: &NetLayout, rows: usize) -> Batch {
    common::batch(l, rows, |r, u| (r * l.num_uavs + u) % 7 == 3)
}

/// Targets that put samples in every branch: ratios inside and outside the
/// clip range with both signs of advantage, values clipped and not.
fn targets(e: &mut dyn Engine, p: &[f32], b: &Batch, per_uav: bool) -> Targets {
    let (values, per_uav_log_prob) = e.evaluate(p, b);
    let n = per_uav_log_prob.len() / b.rows;
    let log_prob = if per_uav {
        per_uav_log_prob
    } else {
        loss::joint(&per_uav_log_prob, n)
    };
    let shift = pseudo(log_prob.len(), 4);
    Targets {
        old_log_prob: log_prob
            .iter()
            .zip(&shift)
            .map(|(l, s)| l + 0.3 * s)
            .collect(),
        old_value: values
            .iter()
            .zip(pseudo(b.rows, 5))
            .map(|(v, d)| v + 0.3 * d)
            .collect(),
        advantage: pseudo(b.rows, 6),
        ret: pseudo(b.rows, 7),
        teacher_action: Vec::new(),
        teacher_weight: Vec::new(),
    }
}

const LOSS: LossConfig = LossConfig {
    clip: 0.2,
    clip_value: true,
    ent_coef: 0.01,
    vf_coef: 0.5,
    per_uav_ratio: false,
    teacher_coef: 0.0,
    exact_value_clip: true,
};

/// Largest difference in each parameter block, relative to the block's largest burn gradient.
fn worst_relative(l: &NetLayout, a: &[f32], b: &[f32]) -> (f64, String) {
    let mut blocks = Vec::new();
    for (k, d) in l.set.iter().flat_map(|s| s.encoders.iter()).enumerate() {
        blocks.push((format!("encoder W{k}"), d.weight, d.d_in * d.d_out));
        blocks.push((format!("encoder b{k}"), d.bias, d.d_out));
    }
    for (i, d) in l.actor.iter().enumerate() {
        blocks.push((format!("actor W{i}"), d.weight, l.stacks * d.d_in * d.d_out));
        blocks.push((format!("actor b{i}"), d.bias, l.stacks * d.d_out));
    }
    blocks.push(("log_std".into(), l.log_std, 3 * l.num_uavs));
    for (i, d) in l.critic.iter().enumerate() {
        blocks.push((format!("critic W{i}"), d.weight, d.d_in * d.d_out));
        blocks.push((format!("critic b{i}"), d.bias, d.d_out));
    }
    let mut worst = (0.0f64, String::new());
    for (name, at, len) in blocks {
        let scale = b[at..at + len]
            .iter()
            .fold(0.0f64, |m, x| m.max(x.abs() as f64));
        assert!(scale > 0.0, "{name}: burn's gradient is zero");
        let diff = a[at..at + len]
            .iter()
            .zip(&b[at..at + len])
            .map(|(x, y)| (x - y).abs() as f64)
            .fold(0.0f64, |m, d| {
                if d.is_nan() || m.is_nan() {
                    f64::NAN
                } else {
                    m.max(d)
                }
            });
        let rel = diff / scale;
        if rel.is_nan() || rel > worst.0 {
            worst = (rel, name);
        }
    }
    worst
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * (1.0 + b.abs())
}

#[test]
fn fused_gradients_match_burns_on_every_architecture() {
    for (architecture, l) in models() {
        let p = params(&l);
        let b = batch(&l, 90);
        let mut burn = for_layout(l.clone()).engine(EngineKind::Burn);
        let mut fused = for_layout(l.clone()).engine(EngineKind::Fused);
        let (vb, lb) = burn.evaluate(&p, &b);
        let (vf, lf) = fused.evaluate(&p, &b);
        for (x, y) in vb.iter().zip(&vf).chain(lb.iter().zip(&lf)) {
            assert!(
                close(*x as f64, *y as f64, 1e-5),
                "{architecture}: {x} vs {y}"
            );
        }

        let cases = [
            (true, false, 0.0, false),
            (false, false, 0.0, false),
            (true, true, 0.0, false),
            (true, false, 0.7, false),
            (true, false, 0.7, true),
        ];
        for (clip_value, per_uav_ratio, teacher_coef, weighted) in cases {
            let mut t = targets(burn.as_mut(), &p, &b, per_uav_ratio);
            if teacher_coef > 0.0 {
                t.teacher_action = pseudo(b.actions.len(), 9);
            }
            if weighted {
                // Swerve weights: 1 to 3.
                t.teacher_weight = pseudo(b.actions.len(), 10)
                    .iter()
                    .map(|x| 2.0 + x)
                    .collect();
            }
            let cfg = LossConfig {
                clip_value,
                per_uav_ratio,
                teacher_coef,
                ..LOSS
            };
            let mut gb = vec![f32::NAN; l.len];
            let sb = burn.loss_and_grad(&p, &b, &t, &cfg, &mut gb);
            let mut gf = vec![f32::NAN; l.len];
            let sf = fused.loss_and_grad(&p, &b, &t, &cfg, &mut gf);
            let pairs = |s: &LossStats| {
                [
                    s.policy_loss,
                    s.value_loss,
                    s.entropy,
                    s.approx_kl,
                    s.teacher_loss,
                ]
            };
            for (x, y) in pairs(&sb).iter().zip(pairs(&sf)) {
                assert!(close(*x, y, 1e-5), "{architecture}: stats {sb:?} vs {sf:?}");
            }
            assert_eq!(sb.clip_fraction, sf.clip_fraction);
            assert!(
                sb.clip_fraction > 0.1 && sb.clip_fraction < 0.9,
                "the targets should clip some samples: {}",
                sb.clip_fraction
            );
            let (rel, block) = worst_relative(&l, &gf, &gb);
            println!(
                "{architecture} clip_value={clip_value} per_uav={per_uav_ratio} teacher={teacher_coef}: worst gradient difference {rel:.2e} of the block's scale ({block})"
            );
            // docs/training.md states this bound (measured: below 1e-6).
            assert!(rel <= 5e-6, "{architecture}: {block} differs by {rel:e}");
        }
    }
}

fn fused_run(l: &NetLayout, isa: Isa, threads: usize) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let p = params(l);
        let b = batch(l, 77);
        let mut e = for_layout(l.clone()).fused(isa).unwrap();
        assert_eq!(e.isa(), isa);
        let (values, log_prob) = e.evaluate(&p, &b);
        let mut grad = vec![f32::NAN; l.len];
        for per_uav_ratio in [false, true] {
            let t = targets(&mut e, &p, &b, per_uav_ratio);
            let cfg = LossConfig {
                per_uav_ratio,
                ..LOSS
            };
            let mut g = vec![f32::NAN; l.len];
            e.loss_and_grad(&p, &b, &t, &cfg, &mut g);
            grad.extend(g);
        }
        (values, log_prob, grad)
    })
}

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// Whether this CPU has what `isa`'s kernels need, asked of the CPU rather
/// than of `Isa::available`, whose answer the test checks.
fn cpu_has(isa: Isa) -> bool {
    match isa {
        Isa::Portable => true,
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma"),
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => is_x86_feature_detected!("avx512f"),
        #[cfg(target_arch = "aarch64")]
        Isa::Neon => std::arch::is_aarch64_feature_detected!("neon"),
        #[allow(unreachable_patterns)]
        _ => false,
    }
}

/// Every instruction set this CPU has gives the portable kernel's bits with
/// 1-3 threads; one it lacks is refused (`Model::fused` errs), never run
/// as another under its name. Prints which sets were compared.
#[test]
fn fused_engine_bits_do_not_depend_on_isa_or_threads() {
    use glide_learn::engine::gemm::UnavailableIsa;
    for (architecture, l) in models() {
        let (v, lp, g) = fused_run(&l, Isa::Portable, 1);
        let (mut ran, mut absent) = (Vec::new(), Vec::new());
        for isa in Isa::ALL {
            if !cpu_has(isa) {
                let refused = for_layout(l.clone()).fused(isa).map(|_| ());
                assert_eq!(
                    refused,
                    Err(UnavailableIsa(isa)),
                    "{isa:?} on a CPU without it"
                );
                absent.push(isa);
                continue;
            }
            ran.push(isa);
            for threads in [1, 2, 3] {
                let (v2, lp2, g2) = fused_run(&l, isa, threads);
                assert!(
                    bits(&v) == bits(&v2) && bits(&lp) == bits(&lp2) && bits(&g) == bits(&g2),
                    "{architecture}: {isa:?} with {threads} threads differs from the portable kernel"
                );
            }
        }
        println!(
            "{architecture}: identical bits on {ran:?}, 1-3 threads; not on this CPU (refused): {absent:?}"
        );
    }
}

/// D-GLIDE's actors run on the live UAVs' rows alone (`engine::fused`): the
/// same bits as the pass over every row, for values, log-probabilities, the
/// loss statistics and every gradient, with UAVs dead in some samples, one
/// dead in every sample (an actor per UAV with no row at all), all dead, and
/// none; sums longer than the products' blocks of 256 terms (300 samples);
/// one engine through every case, so its row buffers are reused.
#[test]
fn leaving_out_dead_uavs_rows_changes_no_bit() {
    type Dead = fn(usize, usize, usize) -> bool;
    let cases: [(&str, Dead); 4] = [
        ("some", |r, u, n| (r * n + u) % 7 == 3),
        ("UAV 1 in every sample", |r, u, _| u == 1 || r % 5 == 2),
        ("every", |_, _, _| true),
        ("no", |_, _, _| false),
    ];
    let stats = |s: &LossStats| {
        [
            s.policy_loss,
            s.value_loss,
            s.entropy,
            s.approx_kl,
            s.clip_fraction,
        ]
        .map(f64::to_bits)
    };
    for (architecture, l) in models() {
        let p = params(&l);
        let n = l.num_uavs;
        let mut reference = for_layout(l.clone())
            .fused(Isa::detect())
            .unwrap()
            .with_dead_rows_skipped(false);
        let mut skipping = for_layout(l.clone()).fused(Isa::detect()).unwrap();
        for (what, dead) in cases {
            let b = common::batch(&l, 300, |r, u| dead(r, u, n));
            let dead_rows = b.mask.iter().filter(|&&m| m == 0.0).count() / 3;
            let (v0, lp0) = reference.evaluate(&p, &b);
            let (v1, lp1) = skipping.evaluate(&p, &b);
            assert_eq!(
                (bits(&v0), bits(&lp0)),
                (bits(&v1), bits(&lp1)),
                "{architecture}, {what} dead UAVs: evaluation"
            );
            for per_uav_ratio in [false, true] {
                let t = targets(&mut reference, &p, &b, per_uav_ratio);
                let cfg = LossConfig {
                    per_uav_ratio,
                    ..LOSS
                };
                let (mut g0, mut g1) = (vec![f32::NAN; l.len], vec![f32::NAN; l.len]);
                let s0 = reference.loss_and_grad(&p, &b, &t, &cfg, &mut g0);
                let s1 = skipping.loss_and_grad(&p, &b, &t, &cfg, &mut g1);
                assert_eq!(
                    stats(&s0),
                    stats(&s1),
                    "{architecture}, {what} dead UAVs, per-UAV ratio {per_uav_ratio}: statistics"
                );
                let differ = g0
                    .iter()
                    .zip(&g1)
                    .filter(|(a, b)| a.to_bits() != b.to_bits())
                    .count();
                assert_eq!(
                    differ, 0,
                    "{architecture}, {what} dead UAVs ({dead_rows} UAV rows), per-UAV ratio {per_uav_ratio}: {differ} gradient values differ"
                );
            }
        }
    }
}

/// With nothing else to learn (advantages, entropy and value weights 0),
/// the teacher term is behaviour cloning: Adam on it alone brings the live
/// UAVs' means onto the teacher's actions, on both engines.
#[test]
fn the_teacher_term_alone_clones_the_teacher() {
    for kind in [EngineKind::Fused, EngineKind::Burn] {
        for (architecture, l) in models() {
            let mut p = params(&l);
            let b = batch(&l, 48);
            let mut e = for_layout(l.clone()).engine(kind);
            let mut t = targets(e.as_mut(), &p, &b, false);
            t.advantage.iter_mut().for_each(|a| *a = 0.0);
            t.teacher_action = pseudo(b.actions.len(), 11);
            let cfg = LossConfig {
                ent_coef: 0.0,
                vf_coef: 0.0,
                teacher_coef: 1.0,
                ..LOSS
            };
            let mut adam = glide_learn::ppo::Adam::new(l.len, 1e-8);
            let mut grad = vec![f32::NAN; l.len];
            let first = e.loss_and_grad(&p, &b, &t, &cfg, &mut grad).teacher_loss;
            let mut last = first;
            for _ in 0..400 {
                last = e.loss_and_grad(&p, &b, &t, &cfg, &mut grad).teacher_loss;
                adam.step(&mut p, &grad, 3e-3);
            }
            println!("{kind:?} {architecture}: teacher loss {first:.4} -> {last:.2e}");
            assert!(
                last < 0.01 * first,
                "{kind:?} {architecture}: {first} -> {last}"
            );
        }
    }
}
