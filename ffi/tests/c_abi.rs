//! The C ABI, called as C calls it: a UAV in caller storage flown from wire
//! bytes decides exactly what the host's mission decides, every step; every
//! bad pointer, length and message is a status, never a crash.
#![allow(unsafe_code)]

use glide_ffi::*;
use glide_kernel::comm::{MAX_BROADCAST_LEN, MAX_REPORT_LEN, make_report};
use glide_kernel::{Mission, Scenario};
use glide_pilot::Pilot;
use glide_policy_runtime::{
    Activation, ActorSpec, Architecture, LayerSpec, ObsLayout, Policy, PolicySpec,
};

/// A per-UAV policy for a 4/4/4 scenario with fixed pseudo-random weights
/// (over the mission block where the scenario's rules have one).
fn policy_bytes(s: &Scenario) -> Vec<u8> {
    let dim = s.local_obs_dim();
    let mut k = 0u32;
    let mut next = |n: usize, scale: f32| -> Vec<f32> {
        (0..n)
            .map(|_| {
                k = k.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                ((k >> 9) as f32 / 8_388_608.0 - 1.0) * scale
            })
            .collect()
    };
    let weights: Vec<[Vec<f32>; 4]> = (0..s.num_uavs)
        .map(|_| {
            [
                next(dim * 16, 0.4),
                next(16, 0.1),
                next(16 * 3, 0.5),
                next(3, 0.1),
            ]
        })
        .collect();
    let layers: Vec<[LayerSpec; 2]> = weights
        .iter()
        .map(|w| {
            [
                LayerSpec {
                    weight: &w[0],
                    bias: &w[1],
                },
                LayerSpec {
                    weight: &w[2],
                    bias: &w[3],
                },
            ]
        })
        .collect();
    let actors: Vec<ActorSpec> = layers
        .iter()
        .enumerate()
        .map(|(i, l)| ActorSpec {
            uav: i as u8,
            layers: l,
        })
        .collect();
    let spec = PolicySpec {
        input: glide_policy_runtime::ActorInput::Observation,
        precision: glide_policy_runtime::Precision::F32,
        architecture: Architecture::PerUav,
        activation: Activation::Relu,
        obs_layout: ObsLayout::LocalView.with_mission(s.rules.extends_observation()),
        obs_dim: dim,
        num_uavs: s.num_uavs,
        num_targets: s.num_targets,
        num_mines: s.num_mines,
        hidden: &[16],
        action_scale: s.max_accel_mps2,
        normalization: None,
        actors: &actors,
    };
    let mut bytes = vec![0u8; spec.encoded_len().unwrap()];
    let n = spec.encode(&mut bytes).unwrap();
    bytes.truncate(n);
    bytes
}

/// Storage aligned for a UAV.
fn storage() -> Vec<u64> {
    assert!(glide_uav_storage_align() <= 8);
    vec![0u64; glide_uav_storage_size().div_ceil(8)]
}

const PAPER: GlideScenario = GlideScenario {
    preset: 0,
    fidelity: 0,
    uavs: 4,
    mines: 4,
    targets: 4,
    broadcast_period_steps: 0,
    settings: core::ptr::null(),
};

const PAPER_MISSION: GlideScenario = GlideScenario { preset: 2, ..PAPER };

#[test]
fn a_uav_in_c_storage_flies_as_the_host_mission_does() {
    fly_as_the_host(Scenario::paper(), &PAPER);
}

/// The paper mission too: the reports carry the UAV's status and its
/// battery's energy, which drains (and is infinite on the paper scenario).
#[test]
fn a_uav_in_c_storage_flies_the_paper_mission_as_the_host_does() {
    let episodes = fly_as_the_host(Scenario::paper_mission(), &PAPER_MISSION);
    let capacity = glide_kernel::Battery::SMALL_QUADROTOR.capacity_j;
    for (steps, energy) in episodes {
        assert!(steps > 10, "{steps}");
        assert!(energy < capacity && energy >= 0.0, "energy {energy}");
    }
    let plain = fly_as_the_host(Scenario::paper(), &PAPER);
    assert!(plain.iter().all(|&(_, e)| e == f32::INFINITY));
}

/// Settings by name: the paper mission with a sphere threat and a smaller
/// battery flies as the host's mission of that scenario.
#[test]
fn a_uav_set_up_by_name_flies_as_the_host_mission_does() {
    let mut s = Scenario::paper_mission();
    s.rules.threat = glide_kernel::ThreatModel::Sphere;
    s.rules.battery.as_mut().unwrap().capacity_j = 60_000.0;
    let c = GlideScenario {
        settings: c"threat = sphere;\nbattery_capacity_j=60000;".as_ptr(),
        ..PAPER_MISSION
    };
    for (steps, energy) in fly_as_the_host(s, &c) {
        assert!(steps > 10 && energy < 60_000.0, "{steps} {energy}");
    }
}

/// Flies UAV 2 of two episodes through the C ABI beside the host's mission;
/// returns each episode's steps and UAV 2's energy in its last report.
fn fly_as_the_host(s: Scenario, c_scenario: &GlideScenario) -> Vec<(u32, f32)> {
    let bytes = policy_bytes(&s);
    let policy = Policy::parse(&bytes).unwrap();
    assert_eq!(glide_self_test(), GlideStatus::Ok);
    let mut episodes = Vec::new();
    for seed in [2u64, 9] {
        let mut mission: Mission = Mission::seeded(s, seed).unwrap();
        let targets: Vec<f32> = mission
            .world()
            .targets()
            .iter()
            .flat_map(|t| [t.centre.x, t.centre.y])
            .collect();
        let mut mem = storage();
        let uav = mem.as_mut_ptr().cast::<u8>();
        let size = glide_uav_storage_size();
        // SAFETY: `mem` is aligned and `size` bytes long; the policy outlives the UAV.
        let status = unsafe {
            glide_uav_init(
                uav,
                size,
                bytes.as_ptr(),
                bytes.len(),
                c_scenario,
                targets.as_ptr(),
                4,
                2,
            )
        };
        assert_eq!(status, GlideStatus::Ok);
        let pilot = Pilot::new(&policy, &s).unwrap();
        let mut actions = [0.0f32; 12];
        let mut steps = 0;
        let mut last_energy = f32::NAN;
        while !mission.is_done() {
            pilot.act(&mission, &mut actions).unwrap();
            let mut mine = [0.0f32; 3];
            assert_eq!(
                // SAFETY: `uav` was initialized above; `mine` holds 3 floats.
                unsafe { glide_uav_act(uav, mine.as_mut_ptr()) },
                GlideStatus::Ok
            );
            assert_eq!(
                mine.map(f32::to_bits),
                [6, 7, 8].map(|k| actions[k].to_bits())
            );
            // What UAV 2 knows destroyed before the step: its report to the
            // base adds it to the step's own.
            let known = mission.view(2).targets_destroyed();
            let step = mission.step(&actions).unwrap();
            let mut wire = [0u8; MAX_BROADCAST_LEN];
            const { assert!(MAX_BROADCAST_LEN >= MAX_REPORT_LEN) };
            let report = make_report(mission.world(), 2);
            last_energy = report.energy_j;
            let n = report.encode(&mut wire).unwrap();
            if seed == 2 {
                // The report's bytes as they would arrive.
                // SAFETY: `uav` initialized; `wire` holds `n` bytes.
                let status = unsafe { glide_uav_sense(uav, wire.as_ptr(), n) };
                assert_eq!(status, GlideStatus::Ok);
            } else {
                // The UAV's own readings, as C flight software has them: the
                // report it writes must be the host's, byte for byte.
                let sightings: Vec<GlideSighting> = report
                    .mines
                    .iter()
                    .map(|m| GlideSighting {
                        index: m.index,
                        triggered: m.destroyed as u8,
                        position: m.position,
                    })
                    .collect();
                let readings = GlideReadings {
                    step: report.step,
                    status: glide_kernel::comm::status_code(report.status),
                    energy_j: report.energy_j,
                    position: report.position.to_array(),
                    velocity: report.velocity.to_array(),
                    targets_destroyed: u32::try_from(report.targets_destroyed.bits()).unwrap(),
                    sightings: sightings.as_ptr(),
                    num_sightings: sightings.len(),
                };
                let mut out = [0u8; MAX_REPORT_LEN];
                let mut written = 0usize;
                // SAFETY: `uav` initialized; `readings` and `out` valid, `written` a local.
                let status = unsafe {
                    glide_uav_report(uav, &readings, out.as_mut_ptr(), out.len(), &mut written)
                };
                assert_eq!(status, GlideStatus::Ok);
                let mut outgoing = report.clone();
                outgoing.targets_destroyed = known.union(report.targets_destroyed);
                let n = outgoing.encode(&mut wire).unwrap();
                assert_eq!(&out[..written], &wire[..n], "the report's bytes");
            }
            if step.comms.broadcast {
                let b = mission.network().base().broadcast(mission.world().steps());
                let n = b.encode(&mut wire).unwrap();
                assert_eq!(
                    // SAFETY: `uav` initialized; `wire` holds `n` bytes.
                    unsafe { glide_uav_receive(uav, wire.as_ptr(), n) },
                    GlideStatus::Ok
                );
            }
            steps += 1;
        }
        assert!(steps > 10, "{steps}");
        episodes.push((steps, last_energy));
    }
    episodes
}

#[test]
fn bad_pointers_lengths_and_bytes_are_statuses() {
    let s = Scenario::paper();
    let bytes = policy_bytes(&s);
    let targets = [0.0f32; 8];
    let mut mem = storage();
    let uav = mem.as_mut_ptr().cast::<u8>();
    let size = glide_uav_storage_size();
    let null = core::ptr::null();
    // SAFETY: every pointer is null, `mem` (aligned, `size` bytes) or a local buffer of the length passed.
    unsafe {
        // Not initialized yet.
        let mut a = [0.0f32; 3];
        assert_eq!(
            glide_uav_act(uav, a.as_mut_ptr()),
            GlideStatus::NotInitialized
        );
        let init = |storage, len, policy: &[u8], scenario: &GlideScenario, uav_index| {
            glide_uav_init(
                storage,
                len,
                policy.as_ptr(),
                policy.len(),
                scenario,
                targets.as_ptr(),
                4,
                uav_index,
            )
        };
        assert_eq!(
            glide_uav_init(
                core::ptr::null_mut(),
                size,
                bytes.as_ptr(),
                bytes.len(),
                &PAPER,
                targets.as_ptr(),
                4,
                0
            ),
            GlideStatus::NullPointer
        );
        assert_eq!(
            init(uav, size - 1, &bytes, &PAPER, 0),
            GlideStatus::BadStorage
        );
        assert_eq!(
            init(uav.add(1), size, &bytes, &PAPER, 0),
            GlideStatus::BadStorage
        );
        assert_eq!(
            init(uav, size, &bytes[..bytes.len() - 1], &PAPER, 0),
            GlideStatus::BadPolicy
        );
        assert_eq!(init(uav, size, &bytes, &PAPER, 4), GlideStatus::BadScenario);
        let other = GlideScenario { mines: 3, ..PAPER };
        assert_eq!(
            init(uav, size, &bytes, &other, 0),
            GlideStatus::PolicyMismatch
        );
        // 5 mines and 3 targets: the observation length of 4 and 4, but not
        // the counts the policy file records.
        let same_length = GlideScenario {
            mines: 5,
            targets: 3,
            ..PAPER
        };
        assert_eq!(
            glide_uav_init(
                uav,
                size,
                bytes.as_ptr(),
                bytes.len(),
                &same_length,
                targets.as_ptr(),
                3,
                0
            ),
            GlideStatus::PolicyMismatch
        );
        let unknown = GlideScenario { preset: 7, ..PAPER };
        assert_eq!(
            init(uav, size, &bytes, &unknown, 0),
            GlideStatus::BadScenario
        );
        // Settings that do not set: an unknown name, no `=`, a battery's
        // field without one, an invalid value, no NUL within the bound.
        let long = vec![b'x'; GLIDE_MAX_SETTINGS_LEN + 1];
        for text in [
            &b"nope=1\0"[..],
            b"threat\0",
            b"hover_power_w=100\0",
            b"uavs=0\0",
            b"length_m=1e39\0",
            b"report_drop_probability=0.3\0",
            &long,
        ] {
            let bad = GlideScenario {
                settings: text.as_ptr().cast(),
                ..PAPER
            };
            assert_eq!(
                init(uav, size, &bytes, &bad, 0),
                GlideStatus::BadScenario,
                "{}",
                String::from_utf8_lossy(&text[..text.len().min(20)])
            );
        }
        let fine = GlideScenario {
            settings: c"fidelity=reference; max_steps = 300; report_drop_probability=0".as_ptr(),
            ..PAPER
        };
        assert_eq!(init(uav, size, &bytes, &fine, 0), GlideStatus::Ok);
        assert_eq!(init(uav, size, &bytes, &PAPER, 0), GlideStatus::Ok);
        assert_eq!(glide_uav_sense(uav, null, 0), GlideStatus::NullPointer);
        assert_eq!(
            glide_uav_sense(uav, b"GL\x01\x01".as_ptr(), 4),
            GlideStatus::BadMessage
        );
        assert_eq!(
            glide_uav_receive(uav, b"junk".as_ptr(), 4),
            GlideStatus::BadMessage
        );
        assert_eq!(
            glide_uav_act(uav, core::ptr::null_mut()),
            GlideStatus::NullPointer
        );
        assert_eq!(glide_uav_act(uav, a.as_mut_ptr()), GlideStatus::Ok);
        assert!(a.iter().all(|v| v.is_finite() && (-1.0..=1.0).contains(v)));
        // The report call: null pointers, too many sightings, a short buffer.
        let none = GlideReadings {
            step: 1,
            status: 1,
            energy_j: f32::INFINITY,
            position: [0.0; 3],
            velocity: [0.0; 3],
            targets_destroyed: 0,
            sightings: core::ptr::null(),
            num_sightings: 0,
        };
        let (mut out, mut written) = ([0u8; 400], 0usize);
        let report = |r: *const GlideReadings, cap: usize, out: &mut [u8; 400], w: &mut usize| {
            glide_uav_report(uav, r, out.as_mut_ptr(), cap, w)
        };
        assert_eq!(
            report(core::ptr::null(), 400, &mut out, &mut written),
            GlideStatus::NullPointer
        );
        let many = GlideReadings {
            num_sightings: 33,
            ..none
        };
        assert_eq!(
            report(&many, 400, &mut out, &mut written),
            GlideStatus::BadMessage
        );
        assert_eq!(
            report(&none, 10, &mut out, &mut written),
            GlideStatus::BadStorage
        );
        for (status, energy_j) in [(3, 1.0), (1, f32::NAN), (1, -1.0)] {
            let bad = GlideReadings {
                status,
                energy_j,
                ..none
            };
            assert_eq!(
                report(&bad, 400, &mut out, &mut written),
                GlideStatus::BadMessage,
                "status {status}, energy {energy_j}"
            );
        }
        assert_eq!(report(&none, 400, &mut out, &mut written), GlideStatus::Ok);
        assert_eq!(written, 4 + 39 + 4);
    }
    // 0.2.0: the first `GlideScenario` with `settings`.
    assert!(glide_version() >= 200);
}
