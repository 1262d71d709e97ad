//! One UAV flown on board from the bytes it has in flight alone (its own
//! report of each step and the base's broadcasts, as wire bytes) decides
//! exactly what the same UAV decides inside the host's mission: the same
//! local view and the same action, bit for bit, every step of an episode.

mod common;
use common::{encode, random_weights};

use glide::kernel::comm::{MAX_BROADCAST_LEN, MAX_REPORT_LEN, local_obs_dim, make_report};
use glide::kernel::{Mission, Scenario};
use glide::pilot::{OnboardUav, Pilot, StartError};
use glide::runtime::{Activation, Architecture, ObsLayout, Policy, PolicySpec};

fn policy_bytes(architecture: Architecture, s: &Scenario) -> Vec<u8> {
    let dim = local_obs_dim(s.num_uavs, s.num_mines, s.num_targets);
    let input = architecture.input_dim(dim, s.num_uavs);
    let actors = architecture.actor_count(s.num_uavs);
    let weights: Vec<_> = (0..actors)
        .map(|k| random_weights(&[input, 32, 32, 3], 1.5, 0.1, &mut (40 + k as u64)))
        .collect();
    let uavs: Vec<u8> = match architecture {
        Architecture::PerUav => (0..s.num_uavs as u8).collect(),
        _ => vec![255],
    };
    let spec = PolicySpec {
        input: glide::runtime::ActorInput::Observation,
        precision: glide::runtime::Precision::F32,
        architecture,
        activation: Activation::Relu,
        obs_layout: ObsLayout::LocalView,
        obs_dim: dim,
        num_uavs: s.num_uavs,
        num_targets: s.num_targets,
        num_mines: s.num_mines,
        hidden: &[32, 32],
        action_scale: s.max_accel_mps2,
        normalization: None,
        actors: &[],
    };
    encode(spec, &weights, &uavs)
}

#[test]
fn a_uav_flown_from_its_bytes_equals_the_host_mission() {
    let s = Scenario::paper();
    for architecture in [Architecture::PerUav, Architecture::Shared] {
        let bytes = policy_bytes(architecture, &s);
        let policy = Policy::parse(&bytes).unwrap();
        for seed in [3u64, 11] {
            let mut mission = <Mission>::seeded(s, seed).unwrap();
            let targets: Vec<[f32; 2]> = mission
                .world()
                .targets()
                .iter()
                .map(|t| [t.centre.x, t.centre.y])
                .collect();
            let pilot = Pilot::new(&policy, &s).unwrap();
            for uav in [0usize, 3] {
                let onboard = <OnboardUav>::new(&policy, &s, &targets, uav).unwrap();
                let dim = onboard.view().obs_dim();
                let (mut a, mut b) = (vec![0.0f32; dim], vec![0.0f32; dim]);
                onboard.view().write_observation(&mut a).unwrap();
                mission.view(uav).write_observation(&mut b).unwrap();
                assert_eq!(bits(&a), bits(&b), "the start view");
            }
            let mut onboard = <OnboardUav>::new(&policy, &s, &targets, 0).unwrap();
            let (mut actions, mut steps, mut broadcasts) = (vec![0.0f32; 12], 0, 0);
            while !mission.is_done() {
                pilot.act(&mission, &mut actions).unwrap();
                let mut mine = [0.0f32; 3];
                onboard.act(&mut mine).unwrap();
                assert_eq!(bits(&mine), bits(&actions[..3]), "step {steps}: the action");
                let step = mission.step(&actions).unwrap();
                let world = mission.world();
                let mut wire = [0u8; MAX_REPORT_LEN];
                let n = make_report(world, 0).encode(&mut wire).unwrap();
                onboard.sense(&wire[..n]).unwrap();
                if step.comms.broadcast {
                    let mut wire = [0u8; MAX_BROADCAST_LEN];
                    let b = mission.network().base().broadcast(world.steps());
                    let n = b.encode(&mut wire).unwrap();
                    onboard.receive(&wire[..n]).unwrap();
                    broadcasts += 1;
                }
                let dim = onboard.view().obs_dim();
                let (mut a, mut b) = (vec![0.0f32; dim], vec![0.0f32; dim]);
                onboard.view().write_observation(&mut a).unwrap();
                mission.view(0).write_observation(&mut b).unwrap();
                assert_eq!(bits(&a), bits(&b), "step {steps}: the view");
                steps += 1;
            }
            assert!(
                steps > 10 && broadcasts > 2,
                "{steps} steps, {broadcasts} broadcasts"
            );
        }
    }
}

#[test]
fn an_onboard_uav_refuses_what_does_not_fit() {
    let s = Scenario::paper();
    let bytes = policy_bytes(Architecture::PerUav, &s);
    let policy = Policy::parse(&bytes).unwrap();
    let targets = [[0.0f32, 0.0]; 4];
    assert!(matches!(
        <OnboardUav>::new(&policy, &s, &targets[..3], 0),
        Err(StartError::Scenario(_))
    ));
    assert!(matches!(
        <OnboardUav>::new(&policy, &s, &targets, 4),
        Err(StartError::Scenario(_))
    ));
    // A target the kernel would refuse in a layout: NaN, infinite, far off the arena.
    for bad in [f32::NAN, f32::INFINITY, 1e30] {
        let mut off = targets;
        off[2] = [bad, 0.0];
        assert!(
            matches!(
                <OnboardUav>::new(&policy, &s, &off, 0),
                Err(StartError::Targets(_))
            ),
            "a target at x = {bad} was accepted"
        );
    }
    let other = s.with_counts(4, 3, 4);
    let targets3 = [[0.0f32, 0.0]; 4];
    assert!(matches!(
        <OnboardUav>::new(&policy, &other, &targets3, 0),
        Err(StartError::Policy(_))
    ));
    // More targets than the wire's 32-bit masks carry, though the view's
    // capacity holds them: refused at the start, not at the first message.
    let many = s.with_counts(4, 4, 33);
    let xy: Vec<[f32; 2]> = (0..33).map(|k| [k as f32 * 10.0 - 160.0, 0.0]).collect();
    assert!(matches!(
        OnboardUav::<'_, 64, 64, 64>::new(&policy, &many, &xy, 0),
        Err(StartError::Scenario(
            glide::kernel::ConfigError::OverCapacity {
                field: "num_targets",
                value: 33,
                capacity: 32
            }
        ))
    ));
    let mut onboard = <OnboardUav>::new(&policy, &s, &targets, 0).unwrap();
    assert!(onboard.sense(b"not a report").is_err());
    assert!(onboard.receive(&[0u8; 3]).is_err());
}

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}
