//! Replays golden traces of the reference simulator through the kernel.
//!
//! Reads every `*.jsonl` in `../shared/reference/traces/`, or in the directory
//! named by `GLIDE_TRACES_DIR`, rebuilds the scenario and layout from each
//! header, feeds the stored float64 actions, and requires what
//! docs/simulator.md claims: statuses, events and done exactly equal;
//! positions, velocities and observations bit for bit (f32 bits equal, so a
//! NaN or a signed zero counts) with the reference's observation length;
//! each reward within the bound derived in docs/simulator.md ("Reward
//! arithmetic": half an f32 ulp of the reference's reward, plus a few f64
//! ulps) and the return within that plus the f32 running sum's roundings;
//! the end reasons and all six final statistics equal.
//! Every trace is replayed and reported, a failing one included. Schema:
//! `../shared/reference/traces/README.md`. Traces use the reference's y-up axes;
//! glide's (x, y, z) is their (x, z, y).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use glide::kernel::{
    EndReason, EntitySet, Layout, MineStatus, Scenario, TargetStatus, UavStatus, Vec3, World,
};
use serde_json::Value;

/// Half an ulp of `x` in the f32 binade that holds `|x|`: the most that
/// rounding a real number of magnitude at most `|x|` to f32 moves it.
fn half_ulp_f32(x: f64) -> f64 {
    let x = x.abs();
    // Binade exponent of x (subnormals share the smallest normal's ulp).
    let e = if x < f64::from(f32::MIN_POSITIVE) {
        -126
    } else {
        x.log2().floor() as i32
    };
    // log2 can land one off at an exact power of two: take the larger ulp.
    let e = if 2f64.powi(e + 1) <= x { e + 1 } else { e };
    2f64.powi(e - 24)
}

/// Half an ulp of `x` in f64 (the reference's return is an f64 running sum).
fn half_ulp_f64(x: f64) -> f64 {
    x.abs() * f64::EPSILON / 2.0 + f64::MIN_POSITIVE
}

/// The bound of docs/simulator.md on |kernel reward - reference reward| for
/// a step whose reference reward is `r` with `n` UAVs: the kernel computes
/// the reference's f64 operations in its order, except `sqrt` for Python's
/// `** 0.5` (glibc's `pow`, within 0.52 f64 ulp: the two distances differ by
/// at most one ulp), which moves the f64 sum by at most `(16 + n) * 2^-51`;
/// `range_error` adds where a range is not an f32 (the kernel keeps f32
/// ranges); then the kernel rounds once to f32.
fn reward_bound(r: f64, n: usize, range_error: f64) -> f64 {
    let f64_part = (16.0 + n as f64) * 2f64.powi(-51) + range_error;
    half_ulp_f32(r.abs() + f64_part) + f64_part
}

/// The relative error of a range kept as f32 (0 for the traces' integers).
fn f32_rounding(x: f64) -> f64 {
    ((x as f32) as f64 - x).abs() / x
}

fn traces_dir() -> PathBuf {
    match std::env::var_os("GLIDE_TRACES_DIR") {
        Some(dir) => PathBuf::from(dir),
        None => Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/reference/traces"),
    }
}

fn num(v: &Value) -> f64 {
    v.as_f64()
        .unwrap_or_else(|| panic!("expected a number, got {v}"))
}

fn field<'a>(v: &'a Value, key: &str) -> &'a Value {
    v.get(key).unwrap_or_else(|| panic!("missing key `{key}`"))
}

fn list(v: &Value) -> &Vec<Value> {
    v.as_array()
        .unwrap_or_else(|| panic!("expected an array, got {v}"))
}

/// A reference (x, y_up, z) triple as a glide vector (x, z, y_up), rounded to f32.
fn glide_vec(v: &Value) -> Vec3 {
    let a = list(v);
    Vec3::new(num(&a[0]) as f32, num(&a[2]) as f32, num(&a[1]) as f32)
}

fn index_set(v: &Value) -> EntitySet {
    let mut s = EntitySet::EMPTY;
    for i in list(v) {
        s.insert(num(i) as usize);
    }
    s
}

/// The reference observation reordered to glide's axes: per UAV the reference
/// has (live, x, y_up, z, vx, vy_up, vz).
fn glide_obs(reference: &Value, uavs: usize) -> Vec<f32> {
    let mut obs: Vec<f32> = list(reference).iter().map(|v| num(v) as f32).collect();
    let start = obs.len() - 7 * uavs;
    for u in obs[start..].chunks_exact_mut(7) {
        u.swap(2, 3);
        u.swap(5, 6);
    }
    obs
}

fn scenario_of(config: &Value) -> Scenario {
    let c = |k: &str| num(field(config, k));
    let mut s = Scenario::reference().with_counts(
        c("num_uav") as usize,
        c("num_mine") as usize,
        c("num_target") as usize,
    );
    s.length_m = c("length") as f32;
    s.breadth_m = c("bredth") as f32;
    s.height_m = c("max_height") as f32;
    s.max_steps = c("max_time") as u32;
    s.uavs_per_plane = c("uavs_at_plane") as usize;
    s.detection_range_m = c("detection_range") as f32;
    s.destruction_range_m = c("distruction_range") as f32;
    s.max_speed_mps = c("max_uav_speed_dir") as f32;
    s.max_accel_mps2 = c("max_accleration") as f32;
    s.mine_radar_range_m = c("mine_radar_range") as f32;
    s.target_height_m = c("target_height") as f32;
    s.target_clearance_m = c("target_clearence") as f32;
    s
}

fn ground_points(v: &Value) -> Vec<[f32; 2]> {
    list(v)
        .iter()
        .map(|p| {
            let a = list(p);
            [num(&a[0]) as f32, num(&a[2]) as f32]
        })
        .collect()
}

#[derive(Default)]
struct Deviation {
    position: f64,
    velocity: f64,
    observation: f64,
    reward: f64,
    /// Largest |reward - reference| / its derived bound (at most 1 to pass).
    reward_over_bound: f64,
    /// Largest |reward - reference| / half an f32 ulp of the reference's
    /// reward (at most 1 where the f64 sums agree to the bit).
    reward_over_half_ulp: f64,
    /// Comparisons (vectors, observations) whose f32 bits differ.
    bit_differences: usize,
    mismatches: Vec<String>,
}

/// The larger deviation, NaN winning (`f64::max` would drop it).
fn worse(max: f64, d: f64) -> f64 {
    if d.is_nan() || d > max { d } else { max }
}

impl Deviation {
    /// Records `|a - b|` per component into `max`, and a mismatch where the
    /// f32 bits differ (bit for bit: `-0` against `0` or a NaN counts).
    fn vec(&mut self, t: u64, what: &str, a: Vec3, b: Vec3) {
        let ours = a.to_array();
        let theirs = b.to_array();
        self.floats(t, what, &ours, &theirs);
    }

    fn floats(&mut self, t: u64, what: &str, ours: &[f32], theirs: &[f32]) {
        if ours.len() != theirs.len() {
            self.mismatch(t, &format!("{what} length"), ours.len(), theirs.len());
        }
        let max = match what {
            "velocity" => &mut self.velocity,
            "observation" => &mut self.observation,
            _ => &mut self.position,
        };
        let mut differs = false;
        for (x, y) in ours.iter().zip(theirs) {
            *max = worse(*max, (*x as f64 - *y as f64).abs());
            differs |= x.to_bits() != y.to_bits();
        }
        if differs {
            self.bit_differences += 1;
            self.mismatch(t, what, ours, theirs);
        }
    }

    fn mismatch(
        &mut self,
        t: u64,
        what: &str,
        ours: impl std::fmt::Debug,
        theirs: impl std::fmt::Debug,
    ) {
        if self.mismatches.len() < 8 {
            self.mismatches.push(format!(
                "step {t}: {what}: kernel {ours:?}, reference {theirs:?}"
            ));
        }
    }

    fn passes(&self) -> bool {
        // `<=` is false for NaN: a NaN reward deviation fails.
        self.mismatches.is_empty() && self.bit_differences == 0 && self.reward_over_bound <= 1.0
    }
}

fn uav_status(s: &str) -> UavStatus {
    match s {
        "operational" => UavStatus::Operational,
        "destroyed" => UavStatus::Destroyed,
        other => panic!("unknown UAV status {other}"),
    }
}

fn target_status(s: &str) -> TargetStatus {
    match s {
        "operational" => TargetStatus::Operational,
        "destroyed" => TargetStatus::Destroyed,
        other => panic!("unknown target status {other}"),
    }
}

fn mine_status(s: &str) -> MineStatus {
    match s {
        "hidden" => MineStatus::Hidden,
        "found" => MineStatus::Found,
        "destroyed" => MineStatus::Destroyed,
        other => panic!("unknown mine status {other}"),
    }
}

fn statuses<T>(v: &Value, parse: fn(&str) -> T) -> Vec<T> {
    list(v)
        .iter()
        .map(|s| parse(s.as_str().expect("status string")))
        .collect()
}

fn replay(path: &Path) -> Deviation {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text
        .lines()
        .map(|l| serde_json::from_str::<Value>(l).expect("valid JSON line"));
    let header = lines.next().expect("a header line");
    assert_eq!(field(&header, "type"), "header");
    let scenario = scenario_of(field(&header, "config"));
    let layout_v = field(&header, "layout");
    let layout = Layout::from_points(
        &ground_points(field(layout_v, "targets_ground_raw")),
        &ground_points(field(layout_v, "mines_raw")),
    )
    .expect("layout within capacity");
    let mut world = World::new(scenario, &layout).expect("valid scenario and layout");
    let n = scenario.num_uavs;
    let config = field(&header, "config");
    let range_error = f32_rounding(num(field(config, "distruction_range")))
        + f32_rounding(num(field(config, "mine_radar_range")));
    // The return's bound: each step's reward bound, plus the roundings of
    // the kernel's f32 running sum and of the reference's f64 one.
    let (mut return_bound, mut reference_sum) = (0.0f64, 0.0f64);
    let mut dev = Deviation::default();
    let mut obs = vec![0.0f32; world.global_obs_dim()];

    for (u, start) in world.uavs().iter().zip(list(field(layout_v, "uav_start"))) {
        dev.vec(0, "position", u.position, glide_vec(start));
    }
    for (t, centre) in world
        .targets()
        .iter()
        .zip(list(field(layout_v, "target_centers")))
    {
        dev.vec(0, "position", t.centre, glide_vec(centre));
    }
    world.write_global_observation(&mut obs).unwrap();
    dev.floats(
        0,
        "observation",
        &obs,
        &glide_obs(field(&header, "obs0"), n),
    );

    let mut done = false;
    let mut end = None;
    let mut summarized = false;
    for line in lines {
        match field(&line, "type").as_str() {
            Some("step") => {}
            Some("summary") => {
                let stat = field(&line, "stat");
                let st = world.stats();
                let count = |f: &dyn Fn(usize) -> bool, len: usize| {
                    (0..len).filter(|&i| f(i)).count() as u32
                };
                let (targets, mines) = (world.targets(), world.mines());
                let pairs = [
                    ("num_live_uav", st.uavs_live),
                    (
                        "num_live_targets",
                        count(
                            &|i| targets[i].status == TargetStatus::Operational,
                            targets.len(),
                        ),
                    ),
                    ("num_destroyed_targets", st.targets_destroyed),
                    (
                        "num_live_mines",
                        count(&|i| mines[i].status == MineStatus::Found, mines.len()),
                    ),
                    ("num_destroyed_mines", st.mines_triggered),
                    (
                        "num_hidden_mines",
                        count(&|i| mines[i].status == MineStatus::Hidden, mines.len()),
                    ),
                ];
                for (key, ours) in pairs {
                    let theirs = num(field(stat, key)) as u32;
                    if ours != theirs {
                        dev.mismatch(st.steps as u64, key, ours, theirs);
                    }
                }
                let ret = num(field(&line, "episode_return"));
                let within = (st.episode_return as f64 - ret).abs() <= return_bound; // false for NaN
                if !within {
                    dev.mismatch(st.steps as u64, "episode_return", st.episode_return, ret);
                }
                let theirs: Vec<&str> = list(field(&line, "reason"))
                    .iter()
                    .map(|r| r.as_str().expect("reason string"))
                    .collect();
                let ours = end_reasons(&world, end);
                if ours != theirs {
                    dev.mismatch(st.steps as u64, "reason", ours, theirs);
                }
                summarized = true;
                continue;
            }
            other => panic!("unknown line type {other:?}"),
        }
        let t = num(field(&line, "t")) as u64;
        if done {
            dev.mismatch(t, "step after done", "episode over", "step");
            break;
        }
        // Reference actions are (x, y_up, z) per UAV: glide's (x, y, z_up) swaps the last two.
        let mut actions: Vec<f64> = list(field(&line, "action")).iter().map(num).collect();
        for a in actions.chunks_exact_mut(3) {
            a.swap(1, 2);
        }
        let out = world.step(&actions).expect("step accepted");
        done = out.end.is_some();
        end = out.end;
        let want_done = field(&line, "done").as_bool().expect("done flag");
        if done != want_done {
            dev.mismatch(t, "done", done, want_done);
        }
        let theirs = num(field(&line, "reward"));
        let deviation = (out.reward as f64 - theirs).abs();
        let bound = reward_bound(theirs, n, range_error);
        dev.reward = worse(dev.reward, deviation);
        dev.reward_over_bound = worse(dev.reward_over_bound, deviation / bound);
        dev.reward_over_half_ulp =
            worse(dev.reward_over_half_ulp, deviation / half_ulp_f32(theirs));
        reference_sum += theirs;
        return_bound +=
            bound + half_ulp_f32(world.stats().episode_return as f64) + half_ulp_f64(reference_sum);

        for (u, (p, v)) in world.uavs().iter().zip(
            list(field(&line, "uav_pos"))
                .iter()
                .zip(list(field(&line, "uav_vel"))),
        ) {
            dev.vec(t, "position", u.position, glide_vec(p));
            dev.vec(t, "velocity", u.velocity, glide_vec(v));
        }
        let ours: Vec<_> = world.uavs().iter().map(|u| u.status).collect();
        let theirs = statuses(field(&line, "uav_status"), uav_status);
        if ours != theirs {
            dev.mismatch(t, "uav_status", ours, theirs);
        }
        let ours: Vec<_> = world.targets().iter().map(|x| x.status).collect();
        let theirs = statuses(field(&line, "target_status"), target_status);
        if ours != theirs {
            dev.mismatch(t, "target_status", ours, theirs);
        }
        let ours: Vec<_> = world.mines().iter().map(|x| x.status).collect();
        let theirs = statuses(field(&line, "mine_status"), mine_status);
        if ours != theirs {
            dev.mismatch(t, "mine_status", ours, theirs);
        }

        let ev = field(&line, "events");
        let e = &out.events;
        let sets = [
            ("targets_destroyed", e.targets_destroyed),
            ("mines_found", e.mines_found),
            // The reference names the mines a UAV flew into `mines_destroyed`.
            ("mines_destroyed", e.mines_triggered),
            ("uavs_destroyed", e.uavs_destroyed),
        ];
        for (key, ours) in sets {
            let theirs = index_set(field(ev, key));
            if ours != theirs {
                dev.mismatch(
                    t,
                    key,
                    ours.iter().collect::<Vec<_>>(),
                    theirs.iter().collect::<Vec<_>>(),
                );
            }
        }
        let mut pushed = EntitySet::EMPTY;
        let mut contacts = 0u32;
        for c in list(field(ev, "uav_uav_contacts")) {
            pushed.insert(num(field(c, "uav")) as usize);
            let shift = glide_vec(field(c, "shift"));
            contacts += (shift.length() / scenario.contact_push_m).round() as u32;
        }
        if e.uavs_pushed != pushed || e.contacts != contacts {
            dev.mismatch(
                t,
                "uav_uav_contacts",
                (e.uavs_pushed.iter().collect::<Vec<_>>(), e.contacts),
                (pushed.iter().collect::<Vec<_>>(), contacts),
            );
        }

        world.write_global_observation(&mut obs).unwrap();
        dev.floats(t, "observation", &obs, &glide_obs(field(&line, "obs"), n));
    }
    if !done {
        dev.mismatch(world.steps() as u64, "episode end", "still running", "done");
    }
    if !summarized {
        dev.mismatch(world.steps() as u64, "summary line", "expected", "missing");
    }
    dev
}

/// The reference's `info["reason"]` for the kernel's final state (its
/// section 9), checked against the kernel's own end reason.
fn end_reasons(world: &World, end: Option<EndReason>) -> Vec<&'static str> {
    let mut reasons = Vec::new();
    let all_down = world
        .targets()
        .iter()
        .all(|t| t.status != TargetStatus::Operational);
    if all_down {
        reasons.push("all targets are down");
    }
    if world.steps() >= world.scenario().max_steps {
        reasons.push("maximum time limit excided");
        if world.stats().uavs_live == 0 {
            reasons.push("all uavs are down");
        }
    }
    let kernel = match end {
        Some(EndReason::AllTargetsDestroyed) if all_down => "all targets are down",
        Some(EndReason::TimeLimit) if !all_down => "maximum time limit excided",
        _ => "the kernel's end reason disagrees",
    };
    if reasons.first() != Some(&kernel) {
        reasons.insert(0, "the kernel's end reason disagrees");
    }
    reasons
}

#[test]
fn replays_every_reference_trace() {
    let dir = traces_dir();
    let mut paths: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("cannot read the traces directory {}: {e}", dir.display()))
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "jsonl"))
        .collect();
    paths.sort();
    assert!(!paths.is_empty(), "no *.jsonl traces in {}", dir.display());

    let mut failed = String::new();
    for path in &paths {
        let name = path.file_name().unwrap().to_string_lossy();
        // A trace that cannot even be replayed is reported, and the others still run.
        let d = match std::panic::catch_unwind(|| replay(path)) {
            Ok(d) => d,
            Err(e) => {
                let why = e
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default();
                println!("{name}: cannot replay: {why}");
                let _ = write!(failed, " {name}");
                continue;
            }
        };
        println!(
            "{name}: max |dp| {:.3e} m, |dv| {:.3e} m/s, |dobs| {:.3e}, |dr| {:.3e} \
             ({:.3} of its bound, {:.3} of half an f32 ulp), bit differences {}, mismatches {}",
            d.position,
            d.velocity,
            d.observation,
            d.reward,
            d.reward_over_bound,
            d.reward_over_half_ulp,
            d.bit_differences,
            d.mismatches.len()
        );
        for m in &d.mismatches {
            println!("    {m}");
        }
        if !d.passes() {
            let _ = write!(failed, " {name}");
        }
    }
    assert!(failed.is_empty(), "traces that deviate:{failed}");
}
