//! Input stages (`docs/policy-format.md`, "Input stages"): the egocentric
//! features by hand and under the symmetries they promise, and format
//! version 3, which carries the stage.

mod common;

use glide_policy_runtime::format::{self, FormatError, PLAIN_VERSION, VERSION};
use glide_policy_runtime::{
    Activation, ActorInput, ActorSpec, Architecture, Egocentric, EncodeError, LayerSpec, ObsLayout,
    Policy, PolicySpec, Precision,
};

/// N = 2, T = 2, M = 2, without the mission block: a 27-value local view
/// (own state 0..7, targets 7..13, mines 13..19, the teammate, the age).
const N: usize = 2;
const T: usize = 2;
const M: usize = 2;
const DIM: usize = 3 * T + 3 * M + 7 * N + 1;
const UNIT: Egocentric = Egocentric {
    x_scale: 1.0,
    y_scale: 1.0,
};

fn features(e: &Egocentric, view: &[f32]) -> Vec<f32> {
    let mut out = vec![f32::NAN; Egocentric::width(T, M)];
    e.write(view, T, M, &mut out);
    out
}

/// Every value a binary fraction, so every feature is exact.
fn view_by_hand(vx: f32, vy: f32) -> [f32; DIM] {
    let mut v = [0.0f32; DIM];
    v[..7].copy_from_slice(&[1.0, 0.125, 0.25, 0.5, vx, vy, 0.0]);
    // Target 0 ahead (north), target 1 destroyed.
    v[7..13].copy_from_slice(&[0.125, 0.75, 1.0, -0.5, 0.5, 0.0]);
    // Mine 0 found to the west, mine 1 hidden.
    v[13..19].copy_from_slice(&[-0.375, 0.25, 1.0, -1.0, -1.0, 1.0]);
    v
}

#[test]
fn features_of_a_view_worked_by_hand() {
    // Flying north at half the speed limit: the target 0.5 ahead, the mine 0.5 to the left.
    let f = features(&UNIT, &view_by_hand(0.0, 0.5));
    #[rustfmt::skip]
    let expected = [
        0.5, 0.0, 0.5,      // target 0: along, left, r
        0.0, 0.0, 0.0,      // target 1 destroyed
        1.0, 0.0, 0.5, 0.5, // mine 0: found, along, left, r
        0.0, 0.0, 0.0, 0.0, // mine 1 hidden
        0.5,                // speed
    ];
    assert_eq!(f, expected);
    // At rest the heading is the x axis: the target is then to the left,
    // the mine behind.
    let f = features(&UNIT, &view_by_hand(0.0, 0.0));
    assert_eq!(&f[..3], &[0.0, 0.5, 0.5]);
    assert_eq!(&f[6..10], &[1.0, -0.5, 0.0, 0.5]);
    assert_eq!(f[14], 0.0);
    // The scales stretch the offsets before they are turned: x counts half.
    let half_x = Egocentric {
        x_scale: 0.5,
        y_scale: 1.0,
    };
    let f = features(&half_x, &view_by_hand(0.0, 0.5));
    assert_eq!(&f[6..10], &[1.0, 0.0, 0.25, 0.25]);
    assert_eq!(Egocentric::for_arena(300.0, 600.0), half_x);
}

/// Deterministic views with found mines, operational targets and a speed
/// above the heading's threshold; hidden mines keep `-1, -1`.
fn views() -> Vec<[f32; DIM]> {
    let mut next = common::uniform(0x2545_f491_4f6c_dd1d);
    (0..200)
        .map(|k| {
            let mut v = [0.0f32; DIM];
            for x in v.iter_mut() {
                *x = next() * 0.9;
            }
            if v[4].abs() + v[5].abs() < 0.01 {
                v[4] = 0.5;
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
            v
        })
        .collect()
}

/// Applies `f` to the own position, the velocity and every known entity's
/// position (not to hidden mines' `-1, -1`).
fn transformed(v: &[f32; DIM], f: impl Fn(f32, f32) -> (f32, f32)) -> [f32; DIM] {
    let mut w = *v;
    let mut at = |i: usize| {
        let (x, y) = f(w[i], w[i + 1]);
        w[i] = x;
        w[i + 1] = y;
    };
    at(1);
    at(4);
    for j in 0..T {
        at(7 + 3 * j);
    }
    for j in 0..M {
        let i = 13 + 3 * j;
        if !(v[i] == -1.0 && v[i + 1] == -1.0) {
            at(i);
        }
    }
    w
}

/// Turning the whole scene a quarter turn changes no feature's bits: the
/// negations are exact and the sums only trade their terms' order, which
/// IEEE addition does not see. Mirroring it across the x axis negates
/// `left` alone, also exactly (`left = a - b` becomes `b - a`), except that a
/// `left` of 0 stays `+0` (`x - x` is `+0`) rather than turning to `-0`.
#[test]
fn features_do_not_see_a_quarter_turn_and_mirror_left() {
    for v in views() {
        let f = features(&UNIT, &v);
        let turned = features(&UNIT, &transformed(&v, |x, y| (-y, x)));
        let bits = |f: &[f32]| f.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&f), bits(&turned), "{v:?}");
        let mirrored = features(&UNIT, &transformed(&v, |x, y| (x, -y)));
        let mut expected = f.clone();
        let negate = |x: &mut f32| *x = if *x == 0.0 { 0.0 } else { -*x };
        for j in 0..T {
            negate(&mut expected[3 * j + 1]);
        }
        for j in 0..M {
            negate(&mut expected[3 * T + 4 * j + 2]);
        }
        assert_eq!(bits(&expected), bits(&mirrored), "{v:?}");
    }
}

/// The weights of a per-UAV egocentric actor of one hidden layer of 5
/// over the view above.
fn spec_parts() -> Weights {
    let din = DIM + Egocentric::width(T, M);
    let w1: Vec<f32> = (0..din * 5)
        .map(|k| ((k * 37 % 101) as f32 - 50.0) / 64.0)
        .collect();
    let b1: Vec<f32> = (0..5).map(|k| k as f32 / 8.0 - 0.25).collect();
    let w2: Vec<f32> = (0..15)
        .map(|k| ((k * 11 % 13) as f32 - 6.0) / 16.0)
        .collect();
    let b2 = vec![0.125, -0.25, 0.0];
    (w1, b1, w2, b2)
}

type Weights = (Vec<f32>, Vec<f32>, Vec<f32>, Vec<f32>);

fn encode(input: ActorInput, obs_layout: ObsLayout, w: &Weights) -> Result<Vec<u8>, EncodeError> {
    encode_dim(input, obs_layout, DIM, w)
}

fn encode_dim(
    input: ActorInput,
    obs_layout: ObsLayout,
    obs_dim: usize,
    w: &Weights,
) -> Result<Vec<u8>, EncodeError> {
    let layers = [
        LayerSpec {
            weight: &w.0,
            bias: &w.1,
        },
        LayerSpec {
            weight: &w.2,
            bias: &w.3,
        },
    ];
    let actors = [ActorSpec {
        uav: 0,
        layers: &layers,
    }];
    let spec = PolicySpec {
        architecture: Architecture::PerUav,
        activation: Activation::Relu,
        obs_layout,
        obs_dim,
        num_uavs: N,
        num_targets: T,
        num_mines: M,
        hidden: &[5],
        action_scale: 10.0,
        normalization: None,
        input,
        actors: &actors,
        precision: Precision::F32,
    };
    let mut bytes = vec![0u8; spec.encoded_len()?];
    let n = spec.encode(&mut bytes)?;
    bytes.truncate(n);
    Ok(bytes)
}

/// The egocentric actor's mean, computed here from the documented formula:
/// the input (the view, then its features), each layer `b_j + x_0 W_0j + ...`
/// in index order, ReLU between.
fn mean_by_formula(view: &[f32], w: &Weights) -> Vec<f32> {
    let mut x = view.to_vec();
    x.extend(features(&UNIT, view));
    let h = common::relu(common::dense(&x, &w.0, &w.1));
    common::dense(&h, &w.2, &w.3)
}

#[test]
fn an_egocentric_actor_is_a_version_3_file_and_flies_its_formula() {
    let w = spec_parts();
    let bytes = encode(ActorInput::Egocentric(UNIT), ObsLayout::LocalView, &w).unwrap();
    assert_eq!(u16::from_le_bytes([bytes[4], bytes[5]]), VERSION);
    assert_eq!(VERSION, 3);
    let policy = Policy::parse(&bytes).unwrap();
    let h = policy.header();
    assert_eq!(h.input, ActorInput::Egocentric(UNIT));
    assert_eq!(h.input_dim(), DIM + 3 * T + 4 * M + 1);
    let actor = policy.actor_for_uav(0).unwrap();
    for v in views().iter().take(40) {
        let mut out = [0.0f32; 3];
        actor.mean(ObsLayout::LocalView, v, &mut out).unwrap();
        let expected = mean_by_formula(v, &w);
        let bits = |f: &[f32]| f.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&out), bits(&expected), "{v:?}");
        // The batch entry point agrees, as for every file.
        let batch: Vec<f32> = [v.as_slice(); 3].concat();
        let mut outs = [0.0f32; 9];
        actor
            .mean_batch(ObsLayout::LocalView, &batch, &mut outs)
            .unwrap();
        assert_eq!(bits(&outs[6..]), bits(&expected));
    }
    // A network version 2 can describe is still written as version 2.
    let dims = (
        vec![0.5f32; DIM * 5],
        vec![0.0f32; 5],
        vec![0.5f32; 15],
        vec![0.0f32; 3],
    );
    let plain = encode(ActorInput::Observation, ObsLayout::LocalView, &dims).unwrap();
    assert_eq!(u16::from_le_bytes([plain[4], plain[5]]), PLAIN_VERSION);
}

/// The version 2 file `plain`, rewritten as version 3 with the network codes
/// `stage`, `body`, the parameter count `count` and `params` (the CRC
/// recomputed).
fn as_version_3(plain: &[u8], stage: u8, body: u8, count: u8, params: &[f32]) -> Vec<u8> {
    let h = format::parse_header(plain).unwrap();
    let end = h.counts_offset() + 2;
    let mut b = plain[..end].to_vec();
    b[4..6].copy_from_slice(&3u16.to_le_bytes());
    b.extend_from_slice(&[stage, body, count]);
    while !b.len().is_multiple_of(4) {
        b.push(0);
    }
    for p in params {
        b.extend_from_slice(&p.to_le_bytes());
    }
    b.extend_from_slice(&plain[h.body_offset..plain.len() - 4]);
    let crc = common::crc32(&b);
    b.extend_from_slice(&crc.to_le_bytes());
    b
}

#[test]
fn version_3_with_the_plain_stage_flies_as_version_2() {
    let dims = (
        (0..DIM * 5)
            .map(|k| (k % 7) as f32 / 8.0 - 0.375)
            .collect::<Vec<_>>(),
        vec![0.25f32; 5],
        (0..15)
            .map(|k| (k % 5) as f32 / 4.0 - 0.5)
            .collect::<Vec<_>>(),
        vec![0.0f32; 3],
    );
    let v2 = encode(ActorInput::Observation, ObsLayout::LocalView, &dims).unwrap();
    let v3 = as_version_3(&v2, 1, 1, 0, &[]);
    let (p2, p3) = (Policy::parse(&v2).unwrap(), Policy::parse(&v3).unwrap());
    assert_eq!(p3.header().version, 3);
    for v in views().iter().take(20) {
        let (mut a, mut b) = ([0.0f32; 3], [0.0f32; 3]);
        p2.actor(0)
            .unwrap()
            .mean(ObsLayout::LocalView, v, &mut a)
            .unwrap();
        p3.actor(0)
            .unwrap()
            .mean(ObsLayout::LocalView, v, &mut b)
            .unwrap();
        assert_eq!(a.map(f32::to_bits), b.map(f32::to_bits));
    }
}

#[test]
fn version_3_network_codes_are_checked() {
    let dims = (
        vec![0.5f32; DIM * 5],
        vec![0.0f32; 5],
        vec![0.5f32; 15],
        vec![0.0f32; 3],
    );
    let v2 = encode(ActorInput::Observation, ObsLayout::LocalView, &dims).unwrap();
    let header = |b: &[u8]| format::parse_header(b).map(|_| ());
    let bad = |field| Err(FormatError::BadField { field });
    assert_eq!(
        header(&as_version_3(&v2, 9, 1, 0, &[])),
        Err(FormatError::BadInputStage { found: 9 })
    );
    assert_eq!(
        header(&as_version_3(&v2, 1, 3, 0, &[])),
        Err(FormatError::BadBody { found: 3 })
    );
    // Body 2, the set body, reads its encoder width next: here the padding's 0.
    assert_eq!(
        header(&as_version_3(&v2, 1, 2, 0, &[])),
        bad("encoder width")
    );
    assert_eq!(
        header(&as_version_3(&v2, 2, 1, 1, &[1.0])),
        bad("input parameters")
    );
    assert_eq!(
        header(&as_version_3(&v2, 1, 1, 2, &[1.0, 1.0])),
        bad("input parameters")
    );
    for p in [0.0, -1.0, f32::NAN, f32::INFINITY] {
        assert_eq!(
            header(&as_version_3(&v2, 2, 1, 2, &[1.0, p])),
            bad("input parameters"),
            "{p}"
        );
    }
    // The egocentric stage on a global observation (26 values for N = 2,
    // T + M = 4): refused.
    let mut global = v2.clone();
    global[8..10].copy_from_slice(&(ObsLayout::Global as u16).to_le_bytes());
    global[10..12].copy_from_slice(&26u16.to_le_bytes());
    assert!(header(&global).is_ok());
    assert_eq!(
        header(&as_version_3(&global, 2, 1, 2, &[1.0, 1.0])),
        bad("input")
    );
    // A version 3 header is cut off before its codes: the bytes needed name them.
    let h = format::parse_header(&v2).unwrap();
    let cut = &as_version_3(&v2, 1, 1, 0, &[])[..h.counts_offset() + 3];
    assert_eq!(
        header(cut),
        Err(FormatError::Truncated {
            needed: 27 + 2 + 1,
            got: cut.len()
        })
    );
    // Its parameters are cut off: the body offset is needed.
    let full = as_version_3(&v2, 2, 1, 2, &[1.0, 1.0]);
    let at = h.counts_offset() + 2 + 3;
    let body = at.next_multiple_of(4) + 8;
    assert_eq!(
        header(&full[..body - 1]),
        Err(FormatError::Truncated {
            needed: body,
            got: body - 1
        })
    );
}

#[test]
fn the_encoder_refuses_the_egocentric_stage_on_a_global_observation() {
    let err = encode_dim(
        ActorInput::Egocentric(UNIT),
        ObsLayout::Global,
        26,
        &spec_parts(),
    );
    assert_eq!(
        err,
        Err(EncodeError::Invalid(FormatError::BadField {
            field: "input"
        }))
    );
}
