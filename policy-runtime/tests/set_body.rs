//! The set body (body code 2) and its input stage, the entities (stage 3;
//! `docs/policy-format.md`): the entity rows of a view worked by hand, a set
//! policy's mean against its documented formula bit for bit on every
//! instruction set this CPU has, the order of the entities, and what the
//! format refuses.

mod common;
use common::{dense, relu};

use glide_policy_runtime::format::{self, FormatError, SET_BODY};
use glide_policy_runtime::{
    Activation, ActorInput, ActorSpec, Architecture, Egocentric, EncodeError, Entities, EntityKind,
    Isa, LayerSpec, ObsLayout, Policy, PolicySpec, Precision,
};

/// N = 2, T = 2, M = 2, without the mission block: a 27-value local view
/// (own state 0..7, targets 7..13, mines 13..19, the teammate 19..26, the age).
const N: usize = 2;
const T: usize = 2;
const M: usize = 2;
const DIM: usize = 3 * T + 3 * M + 7 * N + 1;
const UNIT: Egocentric = Egocentric {
    x_scale: 1.0,
    y_scale: 1.0,
};

/// Every value a binary fraction, so that the offsets are exact.
fn view_by_hand() -> [f32; DIM] {
    let mut v = [0.0f32; DIM];
    // Own: live, at (0.125, 0.25, 0.5), flying north at half the speed limit.
    v[..7].copy_from_slice(&[1.0, 0.125, 0.25, 0.5, 0.0, 0.5, 0.0]);
    // Target 0 ahead, target 1 destroyed.
    v[7..13].copy_from_slice(&[0.125, 0.75, 1.0, -0.5, 0.5, 0.0]);
    // Mine 0 found to the west, mine 1 hidden.
    v[13..19].copy_from_slice(&[-0.375, 0.25, 1.0, -1.0, -1.0, 1.0]);
    // The teammate, live, to the east, flying east, descending.
    v[19..26].copy_from_slice(&[1.0, 0.625, 0.25, 0.25, 0.5, 0.0, -0.25]);
    v[26] = 0.5; // broadcast age
    v
}

fn entities(v: &[f32]) -> Entities<'_> {
    Entities::of(&UNIT, v, N, M, T, false)
}

#[test]
fn entity_rows_of_a_view_worked_by_hand() {
    let v = view_by_hand();
    let e = entities(&v);
    let mut own = [f32::NAN; 9];
    e.write_own(&mut own);
    assert_eq!(own, [1.0, 0.125, 0.25, 0.5, 0.0, 0.5, 0.0, 0.5, 0.5]);
    let near = 1.0 / (0.5f32 + 0.1);
    let row = |kind, j, w| {
        let mut r = vec![f32::NAN; w];
        e.write_row(kind, j, &mut r).then_some(r)
    };
    // Flying north: the target 0.5 ahead, the mine 0.5 to the left, the
    // teammate 0.5 to the right, its eastward velocity to the right too.
    assert_eq!(
        row(EntityKind::Target, 0, 4),
        Some(vec![0.5, 0.0, 0.5, near])
    );
    assert_eq!(row(EntityKind::Target, 1, 4), None);
    assert_eq!(row(EntityKind::Mine, 0, 4), Some(vec![0.0, 0.5, 0.5, near]));
    assert_eq!(row(EntityKind::Mine, 1, 4), None);
    assert_eq!(
        row(EntityKind::Teammate, 0, 8),
        Some(vec![0.0, -0.5, 0.5, near, 0.25, 0.0, -0.5, -0.25])
    );
    // The table: own, then each slot's presence and row (zeros where absent).
    let width = Entities::table_width(N, M, T, false);
    assert_eq!(width, 9 + 2 * 5 + 2 * 5 + 9);
    let mut table = vec![f32::NAN; width];
    e.write_table(&mut table);
    let mut expected = own.to_vec();
    expected.extend([1.0, 0.5, 0.0, 0.5, near, 0.0, 0.0, 0.0, 0.0, 0.0]);
    expected.extend([1.0, 0.0, 0.5, 0.5, near, 0.0, 0.0, 0.0, 0.0, 0.0]);
    expected.extend([1.0, 0.0, -0.5, 0.5, near, 0.25, 0.0, -0.5, -0.25]);
    assert_eq!(table, expected);
}

/// A set policy's parts: encoders of width E = 2, one hidden layer of 3.
struct Parts {
    encoders: Vec<(Vec<f32>, Vec<f32>)>,
    dense: Vec<(Vec<f32>, Vec<f32>)>,
}

const E: usize = 2;

fn parts() -> Parts {
    let weights = |n: usize, seed: usize| -> Vec<f32> {
        (0..n)
            .map(|k| (((k + seed) * 37 % 101) as f32 - 50.0) / 64.0)
            .collect()
    };
    let encoders = EntityKind::ALL
        .iter()
        .enumerate()
        .map(|(k, &kind)| {
            let w = Entities::width(kind, false);
            (weights(w * E, k), vec![0.125 * k as f32 - 0.0625, 0.25])
        })
        .collect();
    let din = 9 + 3 * E;
    let dense = vec![
        (weights(din * 3, 7), vec![0.0, 0.125, -0.25]),
        (weights(3 * 3, 11), vec![0.125, -0.25, 0.0]),
    ];
    Parts { encoders, dense }
}

fn spec_encode(
    p: &Parts,
    architecture: Architecture,
    input: ActorInput,
    precision: Precision,
) -> Result<Vec<u8>, EncodeError> {
    let layers: Vec<LayerSpec> = p
        .encoders
        .iter()
        .chain(&p.dense)
        .map(|(w, b)| LayerSpec { weight: w, bias: b })
        .collect();
    let uav = if architecture == Architecture::Shared {
        format::NO_UAV
    } else {
        0
    };
    let actors = [ActorSpec {
        uav,
        layers: &layers,
    }];
    let spec = PolicySpec {
        architecture,
        activation: Activation::Relu,
        obs_layout: ObsLayout::LocalView,
        obs_dim: DIM,
        num_uavs: N,
        num_targets: T,
        num_mines: M,
        hidden: &[3],
        action_scale: 10.0,
        normalization: None,
        input,
        actors: &actors,
        precision,
    };
    let mut bytes = vec![0u8; spec.encoded_len()?];
    let n = spec.encode(&mut bytes)?;
    bytes.truncate(n);
    Ok(bytes)
}

fn set_policy(p: &Parts) -> Vec<u8> {
    spec_encode(
        p,
        Architecture::Shared,
        ActorInput::Entities(UNIT),
        Precision::F32,
    )
    .unwrap()
}

/// The set policy's mean from the documented formula: the own features,
/// then per kind the mean of `ReLU(row W_k + b_k)` over the present
/// entities (summed in index order from 0, then divided by their count),
/// then the dense layers.
fn mean_by_formula(v: &[f32], p: &Parts) -> Vec<f32> {
    mean_by_formula_for(v, p, (N, M, T))
}

/// [`mean_by_formula`] for a view of `(uavs, mines, targets)`.
fn mean_by_formula_for(v: &[f32], p: &Parts, (n, m, t): (usize, usize, usize)) -> Vec<f32> {
    let e = Entities::of(&UNIT, v, n, m, t, false);
    let mut x = vec![0.0f32; 9];
    e.write_own(&mut x);
    for (k, kind) in EntityKind::ALL.into_iter().enumerate() {
        let w = Entities::width(kind, false);
        let mut sum = vec![0.0f32; E];
        let mut count = 0;
        for j in 0..Entities::slots(kind, n, m, t) {
            let mut row = vec![0.0; w];
            if e.write_row(kind, j, &mut row) {
                let code = relu(dense(&row, &p.encoders[k].0, &p.encoders[k].1));
                for (s, c) in sum.iter_mut().zip(code) {
                    *s += c;
                }
                count += 1;
            }
        }
        if count > 0 {
            sum.iter_mut().for_each(|s| *s /= count as f32);
        }
        x.extend(sum);
    }
    let h = relu(dense(&x, &p.dense[0].0, &p.dense[0].1));
    dense(&h, &p.dense[1].0, &p.dense[1].1)
}

/// Views with every kind of entry (pseudo-random, operational and destroyed
/// targets, hidden, found and destroyed mines, live and dead teammates).
fn views() -> Vec<[f32; DIM]> {
    let mut next = common::uniform(0x2545_f491_4f6c_dd1d);
    (0..120)
        .map(|k| {
            let mut v = [0.0f32; DIM];
            for x in v.iter_mut() {
                *x = next() * 0.9;
            }
            for j in 0..T {
                v[9 + 3 * j] = ((k + j) % 3 != 0) as u8 as f32;
            }
            for j in 0..M {
                let at = 13 + 3 * j;
                match (k + j) % 3 {
                    0 => v[at..at + 3].copy_from_slice(&[-1.0, -1.0, 1.0]),
                    1 => v[at + 2] = 1.0,
                    _ => v[at + 2] = 0.0,
                }
            }
            v[19] = (k % 2) as f32;
            v
        })
        .collect()
}

fn bits(f: &[f32]) -> Vec<u32> {
    f.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn a_set_policy_flies_its_formula_on_every_instruction_set() {
    let p = parts();
    let bytes = set_policy(&p);
    let policy = Policy::parse(&bytes).unwrap();
    let h = policy.header();
    assert_eq!((h.version, h.encoder_width), (3, E));
    assert_eq!(h.input_dim(), 9 + 3 * E);
    assert_eq!(bytes[h.counts_offset() + 3], SET_BODY);
    let actor = policy.actor_for_uav(1).unwrap();
    let isas: Vec<Isa> = Isa::ALL.into_iter().filter(|i| i.available()).collect();
    println!("instruction sets run: {isas:?}");
    let (mut present, mut absent) = (0, 0);
    for v in views() {
        let expected = mean_by_formula(&v, &p);
        for &isa in &isas {
            let mut out = [0.0f32; 3];
            actor
                .mean_on(isa, ObsLayout::LocalView, &v, &mut out)
                .unwrap();
            assert_eq!(bits(&out), bits(&expected), "{isa:?} {v:?}");
            let batch: Vec<f32> = [v.as_slice(); 3].concat();
            let mut outs = [0.0f32; 9];
            actor
                .mean_batch_on(isa, ObsLayout::LocalView, &batch, &mut outs)
                .unwrap();
            assert_eq!(bits(&outs[3..6]), bits(&expected), "{isa:?} batch");
        }
        let e = entities(&v);
        let mut row = [0.0; 8];
        for kind in EntityKind::ALL {
            for j in 0..Entities::slots(kind, N, M, T) {
                if e.write_row(kind, j, &mut row) {
                    present += 1;
                } else {
                    absent += 1;
                }
            }
        }
    }
    assert!(
        present > 100 && absent > 100,
        "{present} present, {absent} absent"
    );
}

/// Two present mines in either slot give the same bits (a sum of two
/// terms does not see their order); which slot a destroyed or hidden mine
/// holds does not matter at all.
#[test]
fn the_order_of_the_mines_changes_no_bit() {
    let p = parts();
    let bytes = set_policy(&p);
    let policy = Policy::parse(&bytes).unwrap();
    let actor = policy.actor_for_uav(0).unwrap();
    let mut swapped = 0;
    for v in views() {
        let mut w = v;
        w[13..16].copy_from_slice(&v[16..19]);
        w[16..19].copy_from_slice(&v[13..16]);
        let (mut a, mut b) = ([0.0f32; 3], [0.0f32; 3]);
        actor.mean(ObsLayout::LocalView, &v, &mut a).unwrap();
        actor.mean(ObsLayout::LocalView, &w, &mut b).unwrap();
        assert_eq!(bits(&a), bits(&b), "{v:?}");
        swapped += usize::from(v[13..16] != v[16..19]);
    }
    assert!(swapped > 50);
}

#[test]
fn the_format_refuses_what_the_set_body_does_not_have() {
    let p = parts();
    let refused = |r: Result<Vec<u8>, EncodeError>, field| {
        assert_eq!(
            r,
            Err(EncodeError::Invalid(FormatError::BadField { field }))
        );
    };
    // One actor every UAV runs, in f32.
    let entities = ActorInput::Entities(UNIT);
    refused(
        spec_encode(&p, Architecture::PerUav, entities, Precision::F32),
        "actors",
    );
    refused(
        spec_encode(&p, Architecture::Shared, entities, Precision::Int8),
        "flags",
    );
    // The entities feed the set body alone, and the set body reads them alone.
    let bytes = set_policy(&p);
    let h = format::parse_header(&bytes).unwrap();
    let at = h.counts_offset() + 2;
    let mut dense_body = bytes.clone();
    dense_body[at + 1] = format::DENSE_BODY;
    assert!(matches!(
        Policy::parse(&dense_body),
        Err(FormatError::BadField { .. } | FormatError::Checksum { .. })
    ));
    assert_eq!(
        format::parse_header(&dense_body).map(|_| ()),
        Err(FormatError::BadField { field: "padding" }),
        "a dense body reads the set body's encoder width as padding"
    );
    let mut plain_stage = bytes.clone();
    plain_stage[at] = 1;
    plain_stage[at + 2] = 0;
    assert!(format::parse_header(&plain_stage).is_err());
    let mut no_width = bytes.clone();
    no_width[at + 3..at + 5].copy_from_slice(&0u16.to_le_bytes());
    assert_eq!(
        format::parse_header(&no_width),
        Err(FormatError::BadField {
            field: "encoder width"
        })
    );
    // An encoder of the wrong width is named.
    let mut q = parts();
    q.encoders[1].0.pop();
    assert_eq!(
        spec_encode(&q, Architecture::Shared, entities, Precision::F32),
        Err(EncodeError::WrongLength {
            what: "encoder weight",
            expected: 4 * E,
            got: 4 * E - 1
        })
    );
}

/// One parameter set for any fleet: the 2/2/2 file bound to other counts
/// (`Policy::for_scenario`) flies views of those counts by the same formula,
/// bit for bit; it is refused only for the other mission block or counts
/// no view has (a dense body keeps the counts it was made for:
/// `tests/policy_runtime.rs`, `a_policy_refuses_a_scenario_it_was_not_made_for`).
#[test]
fn a_set_policy_flies_any_counts() {
    use glide_policy_runtime::{InferenceError, ScenarioShape};
    let p = parts();
    let bytes = set_policy(&p);
    let policy = Policy::parse(&bytes).unwrap();
    let shape = |n, m, t, mission_block| ScenarioShape {
        num_uavs: n,
        num_mines: m,
        num_targets: t,
        mission_block,
    };
    let mut next = common::uniform(0x9e37_79b9_7f4a_7c15);
    for (n, m, t) in [(1, 0, 1), (3, 5, 1), (6, 6, 6), (16, 16, 16)] {
        let bound = policy.for_scenario(&shape(n, m, t, false)).unwrap();
        let dim = ObsLayout::LocalView.dim(n, m, t);
        assert_eq!(bound.obs_dim(), dim);
        assert_eq!(bound.header().input_dim(), policy.header().input_dim());
        for k in 0..20 {
            let mut v: Vec<f32> = (0..dim).map(|_| next() * 0.9).collect();
            for j in 0..t {
                v[9 + 3 * j] = ((k + j) % 3 != 0) as u8 as f32;
            }
            for j in 0..m {
                let at = 7 + 3 * t + 3 * j;
                v[at + 2] = ((k + j) % 2) as f32;
            }
            for j in 0..n - 1 {
                v[7 + 3 * t + 3 * m + 7 * j] = ((k + j) % 2) as f32;
            }
            let expected = mean_by_formula_for(&v, &p, (n, m, t));
            for uav in [0, n - 1] {
                let mut out = [0.0f32; 3];
                bound
                    .actor_for_uav(uav)
                    .unwrap()
                    .mean(ObsLayout::LocalView, &v, &mut out)
                    .unwrap();
                assert_eq!(bits(&out), bits(&expected), "{n}/{m}/{t}");
            }
        }
        // The file's own counts are still what it records.
        assert!(policy.check_scenario(&shape(n, m, t, false)).is_err() || (n, m, t) == (N, M, T));
    }
    let mismatch = |what, policy, scenario| {
        Err(InferenceError::ScenarioMismatch {
            what,
            policy,
            scenario,
        })
    };
    let bound = |s| policy.for_scenario(&s).map(|_| ());
    assert_eq!(bound(shape(0, 1, 1, false)), mismatch("UAVs", N, 0));
    assert_eq!(bound(shape(255, 1, 1, false)), mismatch("UAVs", N, 255));
    assert_eq!(bound(shape(2, 1, 0, false)), mismatch("targets", T, 0));
    assert_eq!(bound(shape(2, 256, 1, false)), mismatch("mines", M, 256));
    assert_eq!(
        bound(shape(2, 2, 2, true)),
        Err(InferenceError::WrongObsLayout {
            expected: ObsLayout::LocalView,
            got: ObsLayout::LocalViewMission
        })
    );
}

/// The own features and a teammate's row with the mission block, by hand:
/// N = 2, T = 1, M = 1, the view's 21 values, then the own entry, the
/// teammate's entry and the phase.
#[test]
fn entity_rows_with_the_mission_block_by_hand() {
    let mut v = vec![0.0f32; 21 + 11];
    v[..7].copy_from_slice(&[1.0, 0.0, 0.0, 0.5, 0.5, 0.0, 0.0]); // flying east
    v[7..10].copy_from_slice(&[0.5, 0.0, 1.0]); // the target 0.5 ahead
    v[10..13].copy_from_slice(&[-1.0, -1.0, 1.0]); // the mine hidden
    v[13..20].copy_from_slice(&[1.0, 0.0, 0.5, 0.25, 0.0, 0.5, 0.0]); // teammate, north of us
    v[20] = 0.25; // broadcast age
    v[21..26].copy_from_slice(&[0.125, -0.25, 0.5, 0.75, 0.0]); // own: base offset, energy, landed
    v[26..31].copy_from_slice(&[0.5, 0.5, 0.0, 0.375, 1.0]); // teammate's
    v[31] = 1.0; // phase
    let e = Entities::of(&UNIT, &v, 2, 1, 1, true);
    let mut own = [f32::NAN; 15];
    e.write_own(&mut own);
    assert_eq!(
        own,
        [
            1.0, 0.0, 0.0, 0.5, 0.5, 0.0, 0.0, 0.25, 0.5, 0.125, -0.25, 0.5, 0.75, 0.0, 1.0
        ]
    );
    let near = 1.0 / (0.5f32 + 0.1);
    let mut row = [f32::NAN; 10];
    assert!(e.write_row(EntityKind::Teammate, 0, &mut row));
    // 0.5 to the left, its northward velocity to the left too, energy 0.375, landed.
    assert_eq!(row, [0.0, 0.5, 0.5, near, 0.25, 0.0, 0.5, 0.0, 0.375, 1.0]);
    let mut target = [f32::NAN; 4];
    assert!(e.write_row(EntityKind::Target, 0, &mut target));
    assert_eq!(target, [0.5, 0.0, 0.5, near]);
    assert!(!e.write_row(EntityKind::Mine, 0, &mut target));
    assert_eq!(Entities::table_width(2, 1, 1, true), 15 + 5 + 5 + 11);
}

/// The set file `set` with its network codes rewritten: `stage`, `body`, the
/// parameter count `count` (its parameters kept where it is 2) and, where
/// given, the encoder width `e`; the rest of the file as it was, the CRC
/// recomputed.
fn recoded(set: &[u8], stage: u8, body: u8, count: u8, e: Option<u16>) -> Vec<u8> {
    let h = format::parse_header(set).unwrap();
    let at = h.counts_offset() + 2;
    let mut b = set[..at].to_vec();
    b.extend_from_slice(&[stage, body, count]);
    if let Some(e) = e {
        b.extend_from_slice(&e.to_le_bytes());
    }
    while !b.len().is_multiple_of(4) {
        b.push(0);
    }
    if count == 2 {
        b.extend_from_slice(&set[h.body_offset - 8..h.body_offset]);
    }
    b.extend_from_slice(&set[h.body_offset..set.len() - 4]);
    let crc = common::crc32(&b);
    b.extend_from_slice(&crc.to_le_bytes());
    b
}

/// The set body's rows of the validation table (`docs/policy-format.md`),
/// each error at the row it belongs to.
#[test]
fn the_set_body_rows_of_the_validation_table() {
    let bytes = set_policy(&parts());
    let h = format::parse_header(&bytes).unwrap();
    let header = |b: &[u8]| format::parse_header(b).map(|_| ());
    let bad = |field| Err(FormatError::BadField { field });
    // As written, and rebuilt unchanged.
    assert_eq!(recoded(&bytes, 3, 2, 2, Some(E as u16)), bytes);
    // Row 14: body 2's encoder width cut off, and 0.
    let at = h.counts_offset() + 2;
    assert_eq!(
        header(&bytes[..at + 4]),
        Err(FormatError::Truncated {
            needed: 29 + 2 * h.num_hidden + h.num_actors,
            got: at + 4
        })
    );
    assert_eq!(
        header(&recoded(&bytes, 3, 2, 2, Some(0))),
        bad("encoder width")
    );
    // Row 16: the entities without the set body, the set body without them.
    assert_eq!(header(&recoded(&bytes, 3, 1, 2, None)), bad("body"));
    assert_eq!(
        header(&recoded(&bytes, 1, 2, 0, Some(E as u16))),
        bad("body")
    );
    assert_eq!(
        header(&recoded(&bytes, 2, 2, 2, Some(E as u16))),
        bad("body")
    );
    // Row 16: normalization, and encoders wider than a layer may be.
    let mut normalized = bytes.clone();
    normalized[15] |= 1;
    assert_eq!(header(&normalized), bad("flags"));
    assert_eq!(
        header(&recoded(&bytes, 3, 2, 2, Some(600))),
        Err(FormatError::LayerTooWide {
            layer: 0,
            width: 600,
            max: 512
        })
    );
    // Row 22: a non-finite encoder weight, named by its offset.
    let mut nan = bytes.clone();
    nan[h.body_offset..h.body_offset + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    let n = nan.len();
    let crc = common::crc32(&nan[..n - 4]);
    nan[n - 4..].copy_from_slice(&crc.to_le_bytes());
    assert_eq!(
        Policy::parse(&nan).map(|_| ()),
        Err(FormatError::NonFiniteWeight {
            offset: h.body_offset
        })
    );
}
