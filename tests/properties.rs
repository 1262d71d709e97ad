//! Property tests: random valid scenarios and arbitrary actions (NaN,
//! infinities, huge values) never panic, keep the state finite and inside the
//! arena, move statuses only forward, and give finite rewards and observations.
//! Invalid scenarios are refused with the field to blame.

use glide::kernel::{
    ContactResponse, Fidelity, Layout, LayoutError, MineProximity, MineStatus, RewardWeights,
    Scenario, StartSlots, StepError, TargetStatus, TargetTest, UavStatus, World,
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
        w in prop::array::uniform7(-5.0f32..5.0),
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
        s.reward_weights = RewardWeights {
            uav_destroyed: w[0],
            target_proximity: w[1],
            mine_proximity: w[2],
            targets_destroyed: w[3],
            mines_found: w[4],
            time: w[5],
            live_uavs: w[6],
        };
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
            Err(LayoutError::MinesDoNotFit { .. }) => return Ok(()),
            Err(e) => panic!("unexpected layout error {e}"),
        };
        let mut world = World::new(scenario, &layout).unwrap();
        let g = world.geometry().clone();
        let n = world.uavs().len();
        let mut obs = vec![0.0f32; world.global_obs_dim()];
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
            for term in [t.uav_destroyed, t.target_proximity, t.mine_proximity, t.targets_destroyed, t.mines_found, t.time, t.live_uavs] {
                prop_assert!(term.is_finite());
            }
            prop_assert!((-1.0..=0.0).contains(&t.target_proximity));
            prop_assert!((-1.0..=0.0).contains(&t.mine_proximity));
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
                prop_assert!(!(*a == UavStatus::Destroyed && *b == UavStatus::Operational));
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
    fn invalid_scenarios_name_the_field(which in 0usize..12, bad in prop::sample::select(vec![f32::NAN, f32::INFINITY, -1.0, 0.0])) {
        let mut s = Scenario::paper();
        let fields: [(&str, &mut f32); 12] = [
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
        ];
        let (name, _) = fields[which];
        *fields[which].1 = bad;
        let err = s.validate().unwrap_err();
        prop_assert_eq!(err.field(), Some(name), "{}", err);
        prop_assert!(World::seeded(s, 1).is_err());
    }
}
