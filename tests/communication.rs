//! D-GLIDE communication: the broadcast schedule, local views against the
//! global state, lossy links, and the wire encoding.

mod common;
use common::refix_crc;

use glide::kernel::comm::{
    Broadcast, DecodeError, KnownMine, LossyLink, MAX_BROADCAST_LEN, MAX_REPORT_LEN, MineSighting,
    PerfectLink, Report, UavRecord, local_obs_dim,
};
use glide::kernel::{
    EntitySet, Layout, MineStatus, Mission, Scenario, UavStatus, Vec3, World, global_obs_dim,
};
use proptest::prelude::*;

/// Deterministic pseudo-random actions in [-1, 1).
fn actions(step: u32, seed: u64, n: usize) -> Vec<f32> {
    (0..3 * n)
        .map(|i| {
            let mut z = seed ^ ((step as u64) << 20) ^ i as u64;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            z ^= z >> 31;
            (z >> 40) as f32 / 8_388_608.0 - 1.0
        })
        .collect()
}

#[test]
fn a_mine_found_by_uav_0_at_step_t_reaches_uav_1_at_t_plus_1() {
    let mut s = Scenario::reference().with_counts(4, 1, 1);
    s.broadcast_period_steps = 100;
    let layout = Layout::from_points(&[[-45.0, 45.0]], &[[0.0, 0.0]]).unwrap();
    let mut world = <World>::new(s, &layout).unwrap();
    // UAV 0 20 m from the mine, the others far away.
    world
        .place_uav(0, Vec3::new(20.0, 0.0, -20.0), Vec3::ZERO)
        .unwrap();
    let mut mission = Mission::with_links(world, PerfectLink, PerfectLink);
    let hold = [0.0f32; 12];
    let step = mission.step(&hold).unwrap();
    assert_eq!(step.outcome.events.mines_found.bits(), 1);
    assert_eq!(
        mission.world().sensed_by(0).mines.bits(),
        1,
        "UAV 0 found it"
    );
    assert!(!step.comms.broadcast);
    let t = mission.world().steps();
    assert!(matches!(mission.view(0).mines()[0], KnownMine::Found(_)));
    assert_eq!(mission.view(1).mines()[0], KnownMine::Unknown);
    assert_eq!(
        mission.network().base().mines()[0],
        KnownMine::Found([0.0, 0.0])
    );

    let step = mission.step(&hold).unwrap();
    assert_eq!(mission.world().steps(), t + 1);
    assert!(step.comms.broadcast, "the step after mine news broadcasts");
    for i in 1..4 {
        assert_eq!(mission.view(i).mines()[0], KnownMine::Found([0.0, 0.0]));
        assert_eq!(mission.view(i).broadcast_age(), 0);
    }
    // No news, no broadcast.
    assert!(!mission.step(&hold).unwrap().comms.broadcast);
    assert_eq!(mission.view(1).broadcast_age(), 1);
}

#[test]
fn teammates_are_exactly_as_of_the_last_periodic_broadcast() {
    const K: u32 = 5;
    let mut s = Scenario::paper().with_counts(4, 0, 4);
    s.broadcast_period_steps = K;
    let mut mission = <Mission>::seeded(s, 3).unwrap();
    let mut history = vec![mission.world().uavs().to_vec()];
    for _ in 0..40 {
        let comms = mission
            .step(&actions(mission.world().steps(), 11, 4))
            .unwrap()
            .comms;
        let world = mission.world();
        let t = world.steps();
        history.push(world.uavs().to_vec());
        assert_eq!(comms.broadcast, t.is_multiple_of(K), "step {t}");
        let b = t - t % K;
        for i in 0..4 {
            let view = mission.view(i);
            assert_eq!(view.broadcast_age(), t - b);
            assert_eq!(*view.own(), world.uavs()[i], "own state is exact");
            for j in (0..4).filter(|&j| j != i) {
                let then = history[b as usize][j];
                let heard = view.teammates()[j];
                assert_eq!(
                    heard.position, then.position,
                    "step {t}, view {i}, teammate {j}"
                );
                assert_eq!(heard.velocity, then.velocity);
                assert_eq!(heard.heard_step, b);
            }
        }
        if world.is_done() {
            break;
        }
    }
}

#[test]
fn with_k_1_and_perfect_links_local_views_equal_the_global_state() {
    let mut checked_deaths = 0;
    let mut checked_mines = 0;
    for seed in 0..12 {
        let mut s = Scenario::paper();
        s.broadcast_period_steps = 1;
        let mut mission = <Mission>::seeded(s, seed).unwrap();
        let (n, m, t) = (4, 4, 4);
        let mut global = vec![0.0f32; global_obs_dim(n, m, t)];
        let mut local = vec![0.0f32; local_obs_dim(n, m, t)];
        // Bit for bit, as docs/communication.md says: f32 bits compared.
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        while !mission.is_done() {
            let out = mission
                .step(&actions(mission.world().steps(), seed, n))
                .unwrap()
                .outcome;
            mission.write_global_observation(&mut global).unwrap();
            let (g_targets, rest) = global.split_at(3 * t);
            let (g_mines, g_uavs) = rest.split_at(3 * m);
            for i in 0..n {
                mission.write_local_observation(i, &mut local).unwrap();
                assert_eq!(
                    bits(&local[..7]),
                    bits(&g_uavs[7 * i..7 * i + 7]),
                    "own state"
                );
                assert_eq!(bits(&local[7..7 + 3 * t]), bits(g_targets), "targets");
                assert_eq!(
                    bits(&local[7 + 3 * t..7 + 3 * t + 3 * m]),
                    bits(g_mines),
                    "mines"
                );
                let mates = &local[7 + 3 * t + 3 * m..local.len() - 1];
                let others: Vec<f32> = (0..n)
                    .filter(|&j| j != i)
                    .flat_map(|j| g_uavs[7 * j..7 * j + 7].to_vec())
                    .collect();
                assert_eq!(bits(mates), bits(&others), "teammates");
                assert_eq!(local[local.len() - 1].to_bits(), 0, "age");
            }
            checked_deaths += out.events.uavs_destroyed.len();
            checked_mines += out.events.mines_found.len();
        }
        let world = mission.world();
        assert!(world.mines().iter().all(|mine| {
            let known = mission.network().base().mines()
                [world.mines().iter().position(|x| x == mine).unwrap()];
            (mine.status == MineStatus::Hidden) == (known == KnownMine::Unknown)
        }));
    }
    assert!(
        checked_deaths > 0 && checked_mines > 0,
        "the episodes must exercise deaths and discoveries"
    );
}

#[test]
fn lossy_links_reproduce_with_the_same_seed() {
    let run = |seed: u64| {
        let mut s = Scenario::paper();
        s.broadcast_period_steps = 2;
        let up = LossyLink::new(PerfectLink, 0.3, 1, seed).unwrap();
        let down = LossyLink::new(PerfectLink, 0.3, 2, seed + 1).unwrap();
        let mut mission = Mission::with_links(<World>::seeded(s, 5).unwrap(), up, down);
        let mut obs = vec![0.0f32; local_obs_dim(4, 4, 4)];
        let mut trace = Vec::new();
        while !mission.is_done() {
            mission
                .step(&actions(mission.world().steps(), 9, 4))
                .unwrap();
            for i in 0..4 {
                mission.write_local_observation(i, &mut obs).unwrap();
                trace.extend(obs.iter().map(|v| v.to_bits()));
            }
        }
        (trace, *mission.comm_stats())
    };
    let (a, sa) = run(1);
    let (b, sb) = run(1);
    let (c, sc) = run(2);
    assert_eq!(a, b);
    assert_eq!(sa, sb);
    assert_ne!(a, c);
    assert!(
        sa.reports_dropped > 0 && sa.broadcasts_dropped > 0,
        "{sa:?}"
    );
    assert_ne!(sa, sc);
}

fn sample_broadcast() -> Broadcast {
    let mut b = Broadcast {
        step: 42,
        uavs: Default::default(),
        num_targets: 4,
        targets_destroyed: EntitySet::from_bits(0b1010),
        mines: Default::default(),
    };
    for i in 0..4 {
        b.uavs
            .push(UavRecord {
                heard_step: 40 + i,
                status: [
                    UavStatus::Operational,
                    UavStatus::Operational,
                    UavStatus::Destroyed,
                    UavStatus::Landed,
                ][i as usize],
                energy_j: if i == 1 {
                    f32::INFINITY
                } else {
                    1000.0 * i as f32
                },
                position: Vec3::new(i as f32, -3.5, 100.25),
                velocity: Vec3::new(0.0, 90.0, -90.0),
            })
            .unwrap();
    }
    for m in [
        KnownMine::Unknown,
        KnownMine::Found([1.5, -2.0]),
        KnownMine::Destroyed([400.0, 12.0]),
    ] {
        b.mines.push(m).unwrap();
    }
    b
}

#[test]
fn broadcast_round_trip_and_errors() {
    let b = sample_broadcast();
    // The longest messages docs/communication.md states.
    assert_eq!(MAX_REPORT_LEN, 4 + 39 + 10 * 32 + 4);
    assert_eq!(MAX_REPORT_LEN, 367);
    assert_eq!(MAX_BROADCAST_LEN, 4 + 11 + 33 * 32 + 9 * 32 + 4);
    assert_eq!(MAX_BROADCAST_LEN, 1363);
    let mut buf = [0u8; MAX_BROADCAST_LEN];
    let n = b.encode(&mut buf).unwrap();
    assert_eq!(n, 4 + 11 + 4 * 33 + 3 * 9 + 4);
    assert_eq!(<Broadcast>::decode(&buf[..n]), Ok(b));
    assert!(matches!(
        <Broadcast>::decode(&buf[..n - 1]),
        Err(DecodeError::Truncated { .. })
    ));
    let mut long = buf[..n].to_vec();
    long.push(0);
    assert_eq!(
        <Broadcast>::decode(&long),
        Err(DecodeError::TrailingBytes { extra: 1 })
    );
    let mut bad = buf[..n].to_vec();
    bad[0] = b'X';
    assert_eq!(<Broadcast>::decode(&bad), Err(DecodeError::BadMagic));
}

/// A report with one sighting: header 4, uav 4, step 5..9, status 9, position
/// 10..22, velocity 22..34, energy 34..38, mask 38..42, sightings 42, then
/// index 43, state 44, x 45..49, y 49..53, CRC 53..57.
fn sample_report_bytes() -> Vec<u8> {
    let mut mines = heapless::Vec::new();
    mines
        .push(MineSighting {
            index: 3,
            position: [12.5, -40.0],
            destroyed: false,
        })
        .unwrap();
    let r: Report = Report {
        uav: 2,
        step: 9,
        status: UavStatus::Operational,
        energy_j: 500.0,
        position: Vec3::new(1.0, 2.0, 3.0),
        velocity: Vec3::new(-1.0, 0.0, 1.0),
        mines,
        targets_destroyed: EntitySet::from_bits(0b11),
    };
    let mut buf = [0u8; MAX_REPORT_LEN];
    let n = r.encode(&mut buf).unwrap();
    assert_eq!(n, 57);
    buf[..n].to_vec()
}

/// A change to encoded bytes and the error it must give.
type Case = (Box<dyn Fn(&mut Vec<u8>)>, DecodeError);

/// Every value and count check of the decoders, each reached with a valid
/// CRC (a corrupted CRC would stop the decoder before them).
#[test]
fn bad_values_and_counts_are_named_behind_a_valid_crc() {
    let nan = f32::NAN.to_le_bytes();
    let report = sample_report_bytes();
    let bad = |field| DecodeError::BadValue { field };
    let report_cases: Vec<Case> = vec![
        (Box::new(|v| v[4] = 64), bad("uav")),
        (Box::new(|v| v[9] = 3), bad("status")),
        (
            Box::new(move |v| v[34..38].copy_from_slice(&nan)),
            bad("energy"),
        ),
        (
            Box::new(|v| v[34..38].copy_from_slice(&(-1.0f32).to_le_bytes())),
            bad("energy"),
        ),
        (
            Box::new(move |v| v[14..18].copy_from_slice(&nan)),
            bad("position"),
        ),
        (
            Box::new(move |v| v[30..34].copy_from_slice(&nan)),
            bad("velocity"),
        ),
        (Box::new(|v| v[43] = 32), bad("sighting.index")),
        (Box::new(|v| v[44] = 3), bad("sighting.state")),
        (
            Box::new(move |v| v[49..53].copy_from_slice(&nan)),
            bad("sighting.position"),
        ),
        (
            // 33 sightings, their 330 bytes present: the count is refused.
            Box::new(|v| {
                v[42] = 33;
                let record = v[43..53].to_vec();
                v.truncate(43);
                for _ in 0..33 {
                    v.extend_from_slice(&record);
                }
                v.extend_from_slice(&[0; 4]);
            }),
            DecodeError::CountOverCapacity {
                field: "sightings",
                value: 33,
                capacity: 32,
            },
        ),
    ];
    for (change, want) in report_cases {
        let mut v = report.clone();
        change(&mut v);
        refix_crc(&mut v);
        assert_eq!(<Report>::decode(&v), Err(want));
    }

    // The sample broadcast: step 4..8, uavs 8, 4 records of 33 bytes from 9
    // (heard 4, status 1, position 12, velocity 12, energy 4), targets 141,
    // mask 142..146, mines 146, 3 records of 9 bytes from 147 (state, x, y), CRC.
    let mut buf = [0u8; MAX_BROADCAST_LEN];
    let n = sample_broadcast().encode(&mut buf).unwrap();
    let broadcast = buf[..n].to_vec();
    let broadcast_cases: Vec<Case> = vec![
        (Box::new(|v| v[9 + 4] = 3), bad("uav.status")),
        (
            Box::new(move |v| v[9 + 29..9 + 33].copy_from_slice(&nan)),
            bad("uav.energy"),
        ),
        (
            Box::new(move |v| v[9 + 5..9 + 9].copy_from_slice(&nan)),
            bad("uav.position"),
        ),
        (
            Box::new(move |v| v[9 + 17..9 + 21].copy_from_slice(&nan)),
            bad("uav.velocity"),
        ),
        (Box::new(|v| v[141] = 2), bad("targets_destroyed")), // bit 3 set, only 2 targets
        (Box::new(|v| v[147] = 3), bad("mine.state")),
        (Box::new(|v| v[148] = 1), bad("mine.position")), // an unknown mine with a position
        (
            Box::new(move |v| v[156 + 1..156 + 5].copy_from_slice(&nan)),
            bad("mine.position"),
        ),
        (
            Box::new(|v| v[141] = 33),
            DecodeError::CountOverCapacity {
                field: "targets",
                value: 33,
                capacity: 32,
            },
        ),
        (
            // 33 UAV records present.
            Box::new(|v| {
                let record = v[9..42].to_vec();
                let rest = v[141..v.len() - 4].to_vec();
                v[8] = 33;
                v.truncate(9);
                for _ in 0..33 {
                    v.extend_from_slice(&record);
                }
                v.extend_from_slice(&rest);
                v.extend_from_slice(&[0; 4]);
            }),
            DecodeError::CountOverCapacity {
                field: "uavs",
                value: 33,
                capacity: 32,
            },
        ),
        (
            // 33 mine records present.
            Box::new(|v| {
                let record = v[147..156].to_vec();
                v[146] = 33;
                v.truncate(147);
                for _ in 0..33 {
                    v.extend_from_slice(&record);
                }
                v.extend_from_slice(&[0; 4]);
            }),
            DecodeError::CountOverCapacity {
                field: "mines",
                value: 33,
                capacity: 32,
            },
        ),
    ];
    for (k, (change, want)) in broadcast_cases.into_iter().enumerate() {
        let mut v = broadcast.clone();
        change(&mut v);
        refix_crc(&mut v);
        assert_eq!(<Broadcast>::decode(&v), Err(want), "case {k}");
    }
    // Several defects: the check docs/communication.md lists first wins.
    let several = |change: &dyn Fn(&mut Vec<u8>)| {
        let mut v = report.clone();
        change(&mut v);
        <Report>::decode(&v)
    };
    assert_eq!(
        several(&|v| {
            v[0] = b'X';
            v[2] = 2
        }),
        Err(DecodeError::BadMagic)
    );
    assert_eq!(
        several(&|v| {
            v[2] = 2;
            v[3] = 9
        }),
        Err(DecodeError::WrongKind { found: 2 })
    );
    assert_eq!(
        several(&|v| {
            v[3] = 9;
            v.truncate(20)
        }),
        Err(DecodeError::UnsupportedVersion { found: 9 })
    );
    assert_eq!(
        several(&|v| {
            v[4] = 32;
            v.push(0)
        }),
        Err(DecodeError::TrailingBytes { extra: 1 })
    );
    assert!(matches!(
        several(&|v| v[4] = 32),
        Err(DecodeError::Checksum { .. })
    ));
}

fn vec3() -> impl Strategy<Value = Vec3> {
    (-1e4f32..1e4, -1e4f32..1e4, -1e4f32..1e4).prop_map(|(x, y, z)| Vec3::new(x, y, z))
}

prop_compose! {
    fn report()(
        uav in 0u8..32,
        step in any::<u32>(),
        status in 0u8..3,
        energy_j in prop_oneof![0.0f32..1e6, Just(f32::INFINITY)],
        position in vec3(),
        velocity in vec3(),
        targets in any::<u32>(),
        sightings in prop::collection::vec((0u8..32, -1e4f32..1e4, -1e4f32..1e4, any::<bool>()), 0..=32),
    ) -> Report {
        let mut mines = heapless::Vec::new();
        for (index, x, y, destroyed) in sightings {
            mines.push(MineSighting { index, position: [x, y], destroyed }).unwrap();
        }
        let status = glide::kernel::comm::status_from_code(status).unwrap();
        Report { uav, step, status, energy_j, position, velocity, mines, targets_destroyed: EntitySet::from_bits(u64::from(targets)) }
    }
}

proptest! {
    #[test]
    fn reports_round_trip(r in report()) {
        let mut buf = [0u8; MAX_REPORT_LEN];
        let n = r.encode(&mut buf).unwrap();
        prop_assert_eq!(<Report>::decode(&buf[..n]), Ok(r));
    }

    #[test]
    fn random_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..1400), kind in 1u8..=2) {
        let _ = <Report>::decode(&bytes);
        let _ = <Broadcast>::decode(&bytes);
        // Past the header too: a valid header followed by garbage.
        let mut framed = vec![b'G', b'L', kind, 1];
        framed.extend_from_slice(&bytes);
        prop_assert!(<Report>::decode(&framed).is_err() || kind == 1);
        prop_assert!(<Broadcast>::decode(&framed).is_err() || kind == 2);
    }

    #[test]
    fn mutated_messages_are_refused_or_equal(
        r in report(),
        flips in prop::collection::vec((any::<prop::sample::Index>(), 1u8..=255), 1..4),
        cut in any::<prop::sample::Index>(),
        truncate in any::<bool>(),
    ) {
        let mut buf = [0u8; MAX_REPORT_LEN];
        let n = r.encode(&mut buf).unwrap();
        let mut bytes = buf[..n].to_vec();
        for (at, x) in flips {
            let i = at.index(n);
            bytes[i] ^= x;
        }
        if truncate {
            bytes.truncate(cut.index(n));
        }
        // A corrupted report must never decode to something else.
        if let Ok(decoded) = <Report>::decode(&bytes) {
            prop_assert_eq!(decoded, r);
        }
    }

    #[test]
    fn mutated_broadcasts_never_panic(flips in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 0..6)) {
        let mut buf = [0u8; MAX_BROADCAST_LEN];
        let n = sample_broadcast().encode(&mut buf).unwrap();
        let mut bytes = buf[..n].to_vec();
        for (at, x) in flips {
            let i = at.index(n);
            bytes[i] ^= x;
        }
        let _ = <Broadcast>::decode(&bytes);
    }
}

/// Drops the first `n` messages offered, then delivers every one at once.
struct DropFirst(u32);

impl glide::kernel::comm::Link for DropFirst {
    fn offer(&mut self) -> glide::kernel::comm::Delivery {
        if self.0 > 0 {
            self.0 -= 1;
            glide::kernel::comm::Delivery::Dropped
        } else {
            glide::kernel::comm::Delivery::After(0)
        }
    }
}

/// A report that is lost does not lose the target it announced: every report
/// carries all the targets its sender knows destroyed, so the next delivered
/// one tells the base, and the broadcast after it the rest of the fleet. (When
/// reports carried only the step's own, 30% lost reports left views that never
/// learned a target had fallen, and UAVs that hovered until the step limit.)
#[test]
fn a_lost_report_does_not_lose_a_destroyed_target() {
    // Two targets, so that the episode goes on after the first falls.
    let mut s = Scenario::reference().with_counts(2, 1, 2);
    s.broadcast_period_steps = 1;
    let layout = Layout::from_points(&[[-45.0, 45.0], [45.0, 45.0]], &[[45.0, -45.0]]).unwrap();
    let mut world = <World>::new(s, &layout).unwrap();
    // UAV 0 above the target, UAV 1 far from it.
    world
        .place_uav(0, Vec3::new(-45.0, 45.0, -15.0), Vec3::ZERO)
        .unwrap();
    world
        .place_uav(1, Vec3::new(40.0, 40.0, 0.0), Vec3::ZERO)
        .unwrap();
    // The first step's two reports are lost.
    let mut mission = Mission::with_links(world, DropFirst(2), PerfectLink);
    let hold = [0.0f32; 6];
    mission.step(&hold).unwrap();
    assert_eq!(
        mission.world().stats().targets_destroyed,
        1,
        "UAV 0 destroyed it"
    );
    assert_eq!(mission.view(0).targets_destroyed().bits(), 1);
    assert!(
        mission.network().base().targets_destroyed().is_empty(),
        "its report was lost"
    );
    assert!(mission.view(1).targets_destroyed().is_empty());
    mission.step(&hold).unwrap();
    assert_eq!(
        mission.network().base().targets_destroyed().bits(),
        1,
        "the next report tells the base"
    );
    assert_eq!(
        mission.view(1).targets_destroyed().bits(),
        1,
        "and its broadcast UAV 1"
    );
}
