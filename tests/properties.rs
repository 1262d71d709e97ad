//! Property tests: random valid scenarios and arbitrary actions (NaN,
//! infinities, huge values) never panic, keep the state finite and inside the
//! arena, move statuses only forward, and give finite rewards and observations.
//! Under random mission rules, energy never goes negative or up, a UAV that
//! is home stays home and counted, and the statistics count what the statuses
//! say. Invalid scenarios are refused with the field to blame.

use glide::kernel::{
    Battery, ContactResponse, Fidelity, Homecoming, Layout, LayoutError, MineProximity, MineStatus,
    MissionRules, RewardWeights, Scenario, StartSlots, StepError, TargetStatus, TargetTest,
    ThreatModel, UavStatus, World,
};
use proptest::prelude::*;

fn fidelity() -> impl Strategy<Value = Fidelity> {
    (any::<bool>(), any::<bool>(), any::<bool>(), any::<bool>()).prop_map(|(a, b, c, d)| Fidelity {
        target_test: if a {
            TargetTest::Anisotropic
        } else {
            TargetTest::Euclidean
        },
        contact: if b {
            ContactResponse::PushTowardsOrigin
        } else {
            ContactResponse::Separate
        },
        mine_proximity: if c {
            MineProximity::AllMines
        } else {
            MineProximity::LiveMinesOnly
        },
        start_slots: if d {
            StartSlots::KeepOutside
        } else {
            StartSlots::Refuse
        },
    })
}

fn rules() -> impl Strategy<Value = MissionRules> {
    (
        any::<bool>(),
        prop::option::of((1.0f32..200_000.0, 1.0f32..2_000.0)),
        any::<bool>(),
    )
        .prop_map(|(home, battery, cylinder)| MissionRules {
            homecoming: if home {
                Homecoming::ReturnToBase
            } else {
                Homecoming::EndAtLastTarget
            },
            battery: battery.map(|(capacity_j, hover_power_w)| Battery {
                capacity_j,
                hover_power_w,
            }),
            threat: if cylinder {
                ThreatModel::Cylinder
            } else {
                ThreatModel::Sphere
            },
        })
}

prop_compose! {
    fn scenario()(
        size in (2.0f32..3000.0, 2.0f32..3000.0, 2.0f32..1000.0),
        counts in (1usize..=16, 0usize..=16, 1usize..=16),
        per_plane in prop::sample::select(vec![4usize, 6, 8]),
        ranges in (0.1f32..500.0, 0.1f32..200.0, 0.1f32..100.0),
        target in (0.1f32..100.0, 0.1f32..50.0, 0.0f32..20.0),
        body in (0.05f32..10.0, 0.0f32..50.0),
        dynamics in (0.1f32..200.0, 0.1f32..100.0, 0.01f32..5.0),
        max_steps in 1u32..60,
        fidelity in fidelity(),
        rules in rules(),
        w in prop::array::uniform::<_, { glide::kernel::REWARD_TERM_COUNT }>(-5.0f32..5.0),
    ) -> Scenario {
        let mut s = Scenario::paper().with_counts(counts.0, counts.1, counts.2);
        (s.length_m, s.breadth_m, s.height_m) = size;
        s.uavs_per_plane = per_plane;
        (s.detection_range_m, s.destruction_range_m, s.mine_radar_range_m) = ranges;
        (s.target_height_m, s.target_footprint_m, s.target_clearance_m) = target;
        (s.body_radius_m, s.contact_push_m) = body;
        (s.max_speed_mps, s.max_accel_mps2, s.dt_s) = dynamics;
        s.max_steps = max_steps;
        s.fidelity = fidelity;
        s.rules = rules;
        s.reward_weights = RewardWeights::from_values(w);
        s
    }
}

/// Any f32 at all, with weight on the awkward ones.
fn action_value() -> impl Strategy<Value = f32> {
    prop_oneof![
        4 => -1.5f32..1.5,
        1 => any::<f32>(),
        1 => prop::sample::select(vec![f32::NAN, f32::INFINITY, f32::NEG_INFINITY, f32::MAX, -f32::MAX, 1e30, -0.0]),
    ]
}

fn mine_rank(s: MineStatus) -> u8 {
    match s {
        MineStatus::Hidden => 0,
        MineStatus::Found => 1,
        MineStatus::Destroyed => 2,
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn random_worlds_stay_sound(
        scenario in scenario(),
        seed in any::<u64>(),
        actions in prop::collection::vec(action_value(), 3 * 16 * 60),
    ) {
        prop_assume!(scenario.validate().is_ok());
        let layout = match Layout::seeded(&scenario, seed) {
            Ok(l) => l,
            Err(LayoutError::MinesDoNotFit { .. } | LayoutError::MineReachesBase { .. }) => return Ok(()),
            Err(e) => panic!("unexpected layout error {e}"),
        };
        let mut world = <World>::new(scenario, &layout).unwrap();
        let g = world.geometry().clone();
        let n = world.uavs().len();
        let mut obs = vec![0.0f32; world.global_obs_dim()];
        let mut energy: Vec<f32> = world.uavs().iter().map(|u| u.energy_j).collect();
        let mut prev = (
            world.uavs().iter().map(|u| u.status).collect::<Vec<_>>(),
            world.targets().iter().map(|t| t.status).collect::<Vec<_>>(),
            world.mines().iter().map(|m| m.status).collect::<Vec<_>>(),
        );
        for chunk in actions.chunks_exact(3 * 16) {
            let out = match world.step(&chunk[..3 * n]) {
                Ok(out) => out,
                Err(StepError::EpisodeOver(_)) => {
                    prop_assert!(world.is_done());
                    break;
                }
                Err(e) => panic!("unexpected step error {e}"),
            };
            prop_assert!(out.reward.is_finite(), "reward {}", out.reward);
            let t = out.terms;
            for term in [t.uav_destroyed, t.target_proximity, t.mine_proximity, t.targets_destroyed, t.mines_found, t.time, t.live_uavs, t.home] {
                prop_assert!(term.is_finite());
            }
            prop_assert!((-1.0..=0.0).contains(&t.target_proximity));
            prop_assert!((-1.0..=0.0).contains(&t.mine_proximity));
            prop_assert!((-1.0..=0.0).contains(&t.home));
            // The home term pays only on the way home: under return to base, once every target is down.
            if scenario.rules.homecoming == Homecoming::EndAtLastTarget
                || world.targets().iter().any(|t| t.is_operational())
            {
                prop_assert_eq!(t.home, 0.0);
            }
            let st = world.stats();
            let count = |s: UavStatus| world.uavs().iter().filter(|u| u.status == s).count() as u32;
            prop_assert_eq!(st.uavs_home, count(UavStatus::Landed));
            prop_assert_eq!(st.uavs_live, n as u32 - count(UavStatus::Destroyed));
            prop_assert!(st.uavs_depleted <= n as u32 - st.uavs_live);
            prop_assert!(st.energy_used_j >= 0.0 && st.energy_used_j.is_finite());
            if st.mission_success() {
                prop_assert!(st.uavs_live > 0 && st.uavs_home == st.uavs_live);
                prop_assert_eq!(st.targets_destroyed as usize, world.targets().len());
            }
            for (u, before) in world.uavs().iter().zip(&energy) {
                match scenario.rules.battery {
                    Some(b) => {
                        prop_assert!(u.energy_j >= 0.0 && u.energy_j <= b.capacity_j, "energy {}", u.energy_j);
                        prop_assert!(u.energy_j <= *before);
                    }
                    None => prop_assert_eq!(u.energy_j, f32::INFINITY),
                }
            }
            energy = world.uavs().iter().map(|u| u.energy_j).collect();
            for u in world.uavs() {
                prop_assert!(u.position.is_finite() && u.velocity.is_finite());
                prop_assert!(u.position.cmpge(g.lo).all() && u.position.cmple(g.hi).all(),
                    "{} outside {}..{}", u.position, g.lo, g.hi);
                prop_assert!(u.velocity.abs().max_element() <= scenario.max_speed_mps);
                if u.status == UavStatus::Destroyed {
                    prop_assert_eq!(u.velocity, glide::kernel::Vec3::ZERO);
                }
            }
            let now = (
                world.uavs().iter().map(|u| u.status).collect::<Vec<_>>(),
                world.targets().iter().map(|t| t.status).collect::<Vec<_>>(),
                world.mines().iter().map(|m| m.status).collect::<Vec<_>>(),
            );
            for (a, b) in prev.0.iter().zip(&now.0) {
                // Flying -> destroyed or landed; destroyed and landed are for good.
                prop_assert!(*a == UavStatus::Operational || a == b, "{:?} -> {:?}", a, b);
            }
            for (a, b) in prev.1.iter().zip(&now.1) {
                prop_assert!(!(*a == TargetStatus::Destroyed && *b == TargetStatus::Operational));
            }
            for (a, b) in prev.2.iter().zip(&now.2) {
                prop_assert!(mine_rank(*a) <= mine_rank(*b));
            }
            prev = now;
            world.write_global_observation(&mut obs).unwrap();
            prop_assert!(obs.iter().all(|v| v.is_finite()));
        }
    }

    #[test]
    fn invalid_scenarios_name_the_field(which in 0usize..14, bad in prop::sample::select(vec![f32::NAN, f32::INFINITY, -1.0, 0.0])) {
        let mut s = Scenario::paper_mission();
        let mut battery = Battery::SMALL_QUADROTOR;
        let fields: [(&str, &mut f32); 14] = [
            ("length_m", &mut s.length_m),
            ("breadth_m", &mut s.breadth_m),
            ("height_m", &mut s.height_m),
            ("detection_range_m", &mut s.detection_range_m),
            ("destruction_range_m", &mut s.destruction_range_m),
            ("mine_radar_range_m", &mut s.mine_radar_range_m),
            ("target_height_m", &mut s.target_height_m),
            ("target_footprint_m", &mut s.target_footprint_m),
            ("body_radius_m", &mut s.body_radius_m),
            ("max_speed_mps", &mut s.max_speed_mps),
            ("max_accel_mps2", &mut s.max_accel_mps2),
            ("dt_s", &mut s.dt_s),
            ("rules.battery.capacity_j", &mut battery.capacity_j),
            ("rules.battery.hover_power_w", &mut battery.hover_power_w),
        ];
        let (name, _) = fields[which];
        *fields[which].1 = bad;
        s.rules.battery = Some(battery);
        let err = s.validate().unwrap_err();
        prop_assert_eq!(err.field(), Some(name), "{}", err);
        prop_assert!(<World>::seeded(s, 1).is_err());
    }
}
