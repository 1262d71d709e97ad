//! The mission rules, each switch both ways: return to base, batteries, the
//! threat model; their observation block and layouts; and a pinned scripted
//! paper mission through `Mission` (landing, the home term, the views' blocks).

use glide_kernel::comm::{LocalView, local_obs_dim};
use glide_kernel::scripted::ScriptedPilot;
use glide_kernel::{
    Battery, EndReason, Fnv1a, GRAVITY_MPS2, Geometry, Homecoming, Layout, LayoutError, Mission,
    MissionRules, Scenario, ThreatModel, UavStatus, Vec3, World, global_obs_dim,
};

/// The paper's field, one target, no mine, with `rules`.
fn one_target(rules: MissionRules, mines: &[[f32; 2]]) -> World {
    let s = Scenario::paper()
        .with_counts(4, mines.len(), 1)
        .with_rules(rules);
    <World>::new(s, &Layout::from_points(&[[-300.0, 300.0]], mines).unwrap()).unwrap()
}

const HOLD: [f32; 12] = [0.0; 12];

fn rules(homecoming: Homecoming, battery: Option<Battery>, threat: ThreatModel) -> MissionRules {
    MissionRules {
        homecoming,
        battery,
        threat,
    }
}

/// Puts UAV 0 over the target (destroying it this step) and the others where given.
fn destroy_the_target(w: &mut World) -> glide_kernel::StepOutcome {
    let c = w.targets()[0].centre;
    w.place_uav(0, Vec3::new(c.x, c.y, c.z + 30.0), Vec3::ZERO)
        .unwrap();
    w.step(&HOLD).unwrap()
}

#[test]
fn the_last_target_ends_the_episode_only_without_return() {
    // A mine UAV 0 finds from over the target, 150 m aside.
    let mine = [[-150.0, 300.0]];
    let mut w = one_target(MissionRules::REFERENCE, &mine);
    let out = destroy_the_target(&mut w);
    assert_eq!(out.end, Some(EndReason::AllTargetsDestroyed));
    assert_eq!(out.terms.home, 0.0);
    assert_eq!(out.terms.mines_found, 1.0);

    let r = rules(Homecoming::ReturnToBase, None, ThreatModel::Sphere);
    let mut w = one_target(r, &mine);
    let out = destroy_the_target(&mut w);
    assert_eq!(out.end, None, "UAV 0 is far from the base");
    assert_eq!(out.events.mines_found.bits(), 1);
    assert_eq!(
        out.terms.mines_found, 0.0,
        "discovery pays nothing on the way home"
    );
    // UAVs 1-3 never left the base box: they land in the step the target falls.
    assert_eq!(out.events.uavs_landed.bits(), 0b1110);
    assert_eq!(w.stats().uavs_home, 3);
    let g = w.geometry().clone();
    let d = g.distance_to_base(w.uavs()[0].position);
    assert!(d > 0.0);
    assert_eq!(
        out.terms.home,
        -f64::from(d) / f64::from(g.diagonal_m) / 4.0
    );
    // Landed UAVs are alive and ignore their actions.
    let landed = w.uavs()[1];
    let out = w.step(&[1.0f32; 12]).unwrap();
    assert_eq!(w.uavs()[1], landed);
    assert_eq!(out.terms.live_uavs, 0.0);
    // UAV 0 flown into the base: the mission is complete.
    w.place_uav(0, g.base_centre, Vec3::ZERO).unwrap();
    let out = w.step(&HOLD).unwrap();
    assert_eq!(out.end, Some(EndReason::MissionComplete));
    assert_eq!(out.terms.home, 0.0);
    let st = w.stats();
    assert!(st.mission_success());
    assert_eq!(st.mission_complete_at, Some(3));
    assert_eq!(st.mission_time_s(1.0), 3.0);
    assert_eq!(st.task_time_s(1.0), 1.0);
    assert_eq!((st.uavs_home, st.uavs_live), (4, 4));
}

/// Landed UAVs are out of play: no energy drawn, nothing sensed, nothing
/// hits them, and they cannot be moved.
#[test]
fn landed_uavs_draw_no_energy_sense_nothing_and_stay() {
    let r = rules(
        Homecoming::ReturnToBase,
        Some(Battery::SMALL_QUADROTOR),
        ThreatModel::Sphere,
    );
    // A mine 260 m from UAV 3's slot (in its detection sphere, were it flying), 90 m outside the base.
    let s = Scenario::paper().with_counts(4, 1, 1).with_rules(r);
    let g = Geometry::new(&s);
    let slot = g.start_slot(3).unwrap();
    let mine = [slot.x - 100.0, slot.y];
    assert!((Vec3::new(mine[0], mine[1], g.ground_z) - slot).length() < s.detection_range_m);
    let mut w = <World>::new(
        s,
        &Layout::from_points(&[[-300.0, 300.0]], &[mine]).unwrap(),
    )
    .unwrap();
    let out = destroy_the_target(&mut w);
    assert_eq!(out.events.uavs_landed.bits(), 0b1110);
    // Still flying in that step's sensing phase, UAV 3 saw the mine.
    assert!(w.sensed_by(3).mines.contains(0));
    let before: Vec<_> = w.uavs().to_vec();
    for _ in 0..5 {
        // UAV 0 hovers far away; the landed ones are commanded to move.
        let mut a = [1.0f32; 12];
        a[..3].fill(0.0);
        w.step(&a).unwrap();
        assert!(
            w.sensed_by(3).mines.is_empty(),
            "a landed UAV sensed a mine"
        );
    }
    for (i, was) in before.iter().enumerate().skip(1) {
        assert_eq!(w.uavs()[i], *was, "UAV {i} moved or drew energy");
        assert_eq!(
            w.place_uav(i, g.base_centre, Vec3::ZERO),
            Err(glide_kernel::PlacementError::Landed { index: i })
        );
    }
    assert!(
        w.uavs()[0].energy_j < before[0].energy_j,
        "the flying UAV draws energy"
    );
    // UAV 0 flown onto landed UAV 3: no contact; UAV 0 lands beside it.
    w.place_uav(0, slot, Vec3::ZERO).unwrap();
    let out = w.step(&HOLD).unwrap();
    assert_eq!(out.events.contacts, 0);
    assert!(out.events.uavs_pushed.is_empty());
    assert_eq!(w.uavs()[3], before[3]);
    assert_eq!(out.end, Some(EndReason::MissionComplete));
}

#[test]
fn a_lost_fleet_does_not_end_the_episode_nor_complete_the_mission() {
    // A cylinder threat, each UAV high over its own mine: everyone dies in
    // the first step.
    for (homecoming, end) in [
        (Homecoming::ReturnToBase, None),
        (Homecoming::EndAtLastTarget, None),
    ] {
        let r = rules(homecoming, None, ThreatModel::Cylinder);
        let s = Scenario::paper().with_counts(4, 4, 1).with_rules(r);
        let g = Geometry::new(&s);
        let mines: Vec<[f32; 2]> = g.start_slots().map(|p| [p.x, p.y]).collect();
        let layout = Layout::from_points(&[[-300.0, 300.0]], &mines).unwrap();
        // Explicit layouts may not put a mine's reach over the base.
        assert!(matches!(
            <World>::new(s, &layout),
            Err(glide_kernel::WorldError::Layout(
                LayoutError::MineReachesBase { index: 0, .. }
            ))
        ));
        let mines = [[0.0, 0.0], [200.0, 0.0], [0.0, 200.0], [200.0, 200.0]];
        let mut w =
            <World>::new(s, &Layout::from_points(&[[-300.0, 300.0]], &mines).unwrap()).unwrap();
        for (i, [x, y]) in mines.into_iter().enumerate() {
            w.place_uav(i, Vec3::new(x, y, 200.0), Vec3::ZERO).unwrap();
        }
        let out = w.step(&HOLD).unwrap();
        assert_eq!(out.events.uavs_destroyed.bits(), 0b1111, "{homecoming:?}");
        assert_eq!(out.end, end);
        assert!(!w.stats().mission_success());
    }
}

#[test]
fn a_cylinder_reaches_any_altitude_a_sphere_does_not() {
    for (threat, dies) in [(ThreatModel::Sphere, false), (ThreatModel::Cylinder, true)] {
        let mut w = one_target(
            rules(Homecoming::EndAtLastTarget, None, threat),
            &[[0.0, 0.0]],
        );
        // 40 m aside and 200 m above the mine: inside the cylinder (55 m), far outside the sphere.
        w.place_uav(0, Vec3::new(40.0, 0.0, -50.0), Vec3::ZERO)
            .unwrap();
        let out = w.step(&HOLD).unwrap();
        assert_eq!(out.events.uavs_destroyed.contains(0), dies, "{threat:?}");
        assert_eq!(out.events.mines_triggered.contains(0), dies);
        // 60 m aside: outside both.
        let mut w = one_target(
            rules(Homecoming::EndAtLastTarget, None, threat),
            &[[0.0, 0.0]],
        );
        w.place_uav(0, Vec3::new(60.0, 0.0, -240.0), Vec3::ZERO)
            .unwrap();
        assert!(w.step(&HOLD).unwrap().events.uavs_destroyed.is_empty());
    }
    // The proximity penalty measures as the threat reaches: 80 m aside and
    // 200 m above the mine (outside both reaches), the cylinder's distance is 80 m.
    let penalty = |threat| {
        let mut w = one_target(
            rules(Homecoming::EndAtLastTarget, None, threat),
            &[[0.0, 0.0]],
        );
        w.place_uav(0, Vec3::new(80.0, 0.0, -50.0), Vec3::ZERO)
            .unwrap();
        let out = w.step(&HOLD).unwrap();
        assert!(out.events.uavs_destroyed.is_empty());
        out.terms.mine_proximity
    };
    let (sphere, cylinder) = (penalty(ThreatModel::Sphere), penalty(ThreatModel::Cylinder));
    assert!(cylinder < sphere - 0.1, "{cylinder} vs {sphere}");
}

#[test]
fn batteries_drain_by_the_power_model_and_an_empty_one_loses_the_uav() {
    // Without a battery energy is infinite and never drawn.
    let mut w = one_target(MissionRules::REFERENCE, &[]);
    assert_eq!(w.step(&[1.0f32; 12]).unwrap().terms.energy, 0.0);
    assert!(w.uavs().iter().all(|u| u.energy_j == f32::INFINITY));
    assert_eq!(w.stats().energy_used_j, 0.0);

    let battery = Battery {
        capacity_j: 3000.0,
        hover_power_w: 150.0,
    };
    let mut w = one_target(
        rules(
            Homecoming::EndAtLastTarget,
            Some(battery),
            ThreatModel::Sphere,
        ),
        &[],
    );
    // Hover: exactly hover_power * dt per step, 150 J of 3000 J each: an
    // energy term of -0.05.
    let hover = w.step(&HOLD).unwrap();
    assert!(w.uavs().iter().all(|u| u.energy_j == 2850.0));
    assert_eq!(w.stats().energy_used_j, 600.0);
    assert_eq!(hover.terms.energy, -600.0 / (4.0 * 3000.0));
    // Full sideways acceleration: P = 150 r sqrt(r), r = |(50, 0, g)| / g.
    let mut side = HOLD;
    side[0] = 1.0;
    w.step(&side).unwrap();
    let r = libm::sqrtf(50.0 * 50.0 + GRAVITY_MPS2 * GRAVITY_MPS2) / GRAVITY_MPS2;
    let want = 2850.0 - 150.0 * (r * libm::sqrtf(r));
    assert_eq!(w.uavs()[0].energy_j, want);
    assert_eq!(w.uavs()[1].energy_j, 2700.0);
    // UAV 0 (1,074 J left, 1,776 needed) cannot fly another full step: it is lost with
    // an empty battery, where it is; the others hover on.
    let p = w.uavs()[0].position;
    let out = w.step(&side).unwrap();
    assert_eq!(out.events.uavs_depleted.bits(), 0b0001);
    assert_eq!(out.events.uavs_destroyed.bits(), 0b0001);
    assert_eq!(out.terms.uav_destroyed, -0.25);
    let u0 = w.uavs()[0];
    assert_eq!(
        (u0.status, u0.energy_j, u0.position, u0.velocity),
        (UavStatus::Destroyed, 0.0, p, Vec3::ZERO)
    );
    let st = w.stats();
    assert_eq!((st.uavs_depleted, st.uavs_live), (1, 3));
    assert!(
        (st.energy_used_j - (12_000.0 - 3.0 * 2550.0)).abs() < 0.01,
        "{}",
        st.energy_used_j
    );
}

#[test]
fn the_mission_block_is_in_both_observations_only_when_the_rules_ask() {
    let (n, m, t) = (4, 0, 1);
    let w = one_target(MissionRules::REFERENCE, &[]);
    assert_eq!(w.global_obs_dim(), global_obs_dim(n, m, t));
    let only_cylinder = rules(Homecoming::EndAtLastTarget, None, ThreatModel::Cylinder);
    assert_eq!(
        one_target(only_cylinder, &[]).global_obs_dim(),
        global_obs_dim(n, m, t)
    );

    let mut w = one_target(MissionRules::PAPER_MISSION, &[]);
    let dim = global_obs_dim(n, m, t) + 5 * n + 1;
    assert_eq!(w.global_obs_dim(), dim);
    assert_eq!(
        w.scenario().local_obs_dim(),
        local_obs_dim(n, m, t) + 5 * n + 1
    );
    let out = destroy_the_target(&mut w);
    assert_eq!(out.events.uavs_landed.bits(), 0b1110);
    let mut obs = vec![0.0f32; dim];
    w.write_global_observation(&mut obs).unwrap();
    let block = &obs[global_obs_dim(n, m, t)..];
    let g = w.geometry().clone();
    let cap = Battery::SMALL_QUADROTOR.capacity_j;
    for (i, u) in w.uavs().iter().enumerate() {
        let e = &block[5 * i..5 * i + 5];
        let d = u.position - g.base_centre;
        let h = g.half_extent;
        assert_eq!(
            e,
            [
                d.x / h.x,
                d.y / h.y,
                d.z / h.z,
                u.energy_j / cap,
                (i > 0) as u8 as f32
            ]
        );
    }
    assert_eq!(block[5 * n], 1.0, "the phase: every target down");

    // A local view with K = 1 and a perfect link carries the same entries.
    let mut s = Scenario::paper_mission().with_counts(4, 0, 1);
    s.broadcast_period_steps = 1;
    let layout = Layout::from_points(&[[-300.0, 300.0]], &[]).unwrap();
    let mut mission = <Mission>::new(s, &layout).unwrap();
    let mut actions = [0.0f32; 12];
    actions[0] = 1.0;
    mission.step(&actions).unwrap();
    mission.step(&HOLD).unwrap();
    let mut global = vec![0.0f32; mission.world().global_obs_dim()];
    mission.write_global_observation(&mut global).unwrap();
    let gb = &global[global_obs_dim(n, m, t)..];
    for i in 0..n {
        let view: &LocalView = mission.view(i);
        assert!(view.has_mission_block());
        let mut local = vec![0.0f32; view.obs_dim()];
        view.write_observation(&mut local).unwrap();
        let lb = &local[local_obs_dim(n, m, t)..];
        assert_eq!(&lb[..5], &gb[5 * i..5 * i + 5], "UAV {i}'s own entry");
        let mates: Vec<usize> = (0..n).filter(|&j| j != i).collect();
        for (slot, j) in mates.into_iter().enumerate() {
            assert_eq!(
                &lb[5 + 5 * slot..10 + 5 * slot],
                &gb[5 * j..5 * j + 5],
                "UAV {i}'s teammate {j}"
            );
        }
        assert_eq!(lb[5 * n], 0.0);
    }
}

#[test]
fn a_cone_reaches_further_the_higher_a_uav_flies() {
    // The mine's reach is 55 m (radar 50, body 5); the ground is at -250 m.
    for (x, z, threat, dies) in [
        (60.0, -240.0, ThreatModel::Cone, true), // 10 m up: 65 m
        (70.0, -240.0, ThreatModel::Cone, false),
        (240.0, -50.0, ThreatModel::Cone, true), // 200 m up: 255 m
        (60.0, -240.0, ThreatModel::Cylinder, false),
        (240.0, -50.0, ThreatModel::Sphere, false),
    ] {
        let mut w = one_target(
            rules(Homecoming::EndAtLastTarget, None, threat),
            &[[0.0, 0.0]],
        );
        w.place_uav(0, Vec3::new(x, 0.0, z), Vec3::ZERO).unwrap();
        let out = w.step(&HOLD).unwrap();
        assert_eq!(
            out.events.uavs_destroyed.contains(0),
            dies,
            "{threat:?} at {x}, {z}"
        );
    }
    // Its layouts keep every mine's reach at the base box's top off the box.
    let mut s = Scenario::paper_mission().with_counts(4, 8, 4);
    s.rules.threat = ThreatModel::Cone;
    let g = Geometry::new(&s);
    let least = s.mine_reach_m() + (g.base_hi.z - g.ground_z);
    for seed in 0..50 {
        for &[x, y] in &Layout::seeded(&s, seed).unwrap().mines {
            assert!(g.ground_distance_to_base(x, y) >= least);
        }
    }
}

#[test]
fn cylinder_layouts_keep_mines_off_the_base() {
    let s = Scenario::paper_mission().with_counts(4, 16, 4);
    let g = Geometry::new(&s);
    let least = s.mine_radar_range_m + s.body_radius_m + s.target_clearance_m;
    let mut near = 0;
    for seed in 0..200 {
        let layout = Layout::seeded(&s, seed).unwrap();
        for &[x, y] in &layout.mines {
            assert!(g.ground_distance_to_base(x, y) >= least);
        }
        // The same seeds under a sphere do put mines there.
        let sphere = Layout::seeded(&s.with_rules(MissionRules::REFERENCE), seed).unwrap();
        near += sphere
            .mines
            .iter()
            .filter(|&&[x, y]| g.ground_distance_to_base(x, y) < least)
            .count();
    }
    assert!(near > 0);
}

/// The scripted pilot flies a whole paper mission through `Mission` (lossy
/// nothing, K = 4): the trajectory, every reward, every observation (global and
/// local, mission blocks included) pinned. A change is a change of semantics.
#[test]
fn a_scripted_paper_mission_is_pinned() {
    let s = Scenario::paper_mission();
    let pilot = ScriptedPilot::for_scenario(&s);
    let mut h = Fnv1a::new();
    let mut ends = Vec::new();
    let mut landed = 0;
    for seed in [3u64, 4, 5] {
        let mut mission: Mission = <Mission>::seeded(s, seed).unwrap();
        let mut global = vec![0.0f32; mission.world().global_obs_dim()];
        let mut local = vec![0.0f32; s.local_obs_dim()];
        let mut actions = [0.0f32; 12];
        while !mission.is_done() {
            for i in 0..4 {
                actions[3 * i..3 * i + 3].copy_from_slice(&pilot.act(mission.view(i)));
            }
            let step = mission.step(&actions).unwrap();
            h.write_f32(step.outcome.reward);
            h.write_f64(step.outcome.terms.home);
            landed += step.outcome.events.uavs_landed.len();
            mission.world().hash_state(&mut h);
            mission.write_global_observation(&mut global).unwrap();
            global.iter().for_each(|v| h.write_f32(*v));
            for i in 0..4 {
                mission.write_local_observation(i, &mut local).unwrap();
                local.iter().for_each(|v| h.write_f32(*v));
            }
        }
        let st = mission.world().stats();
        ends.push((st.end, st.steps, st.uavs_home, st.uavs_live));
    }
    println!("{:#018x} {ends:?}", h.finish());
    assert!(
        landed > 0 && ends.iter().all(|e| e.0 == Some(EndReason::MissionComplete)),
        "{ends:?}"
    );
    assert_eq!(h.finish(), 0x75c2_97de_7787_6dde);
}
