//! The policy runtime: file round trips, one error per defect, no panic on any
//! bytes, and inference that matches a plain reference implementation bit for bit.

mod common;
use common::{Weights, crc32, encode, random_weights, refix_crc, splitmix};

use glide::runtime::format::{Header, parse_header};
use glide::runtime::{
    Activation, ActorSpec, Architecture, EncodeError, FormatError, InferenceError, LayerSpec,
    Normalization, ObsLayout, Policy, PolicySpec,
};
use proptest::prelude::*;

struct Built {
    bytes: Vec<u8>,
    actors: Vec<Weights>,
    mean: Vec<f32>,
    inv_std: Vec<f32>,
}

fn build(
    architecture: Architecture,
    activation: Activation,
    obs_dim: usize,
    uavs: usize,
    hidden: &[usize],
    actor_uavs: &[u8],
    normalized: bool,
) -> Built {
    let gain = 1.0;
    build_with_gain(
        architecture,
        activation,
        obs_dim,
        uavs,
        hidden,
        actor_uavs,
        normalized,
        gain,
    )
}

/// [`build`] with weights uniform in `+-gain / sqrt(fan_in)` and biases in `+-gain / 10`.
#[allow(clippy::too_many_arguments)]
fn build_with_gain(
    architecture: Architecture,
    activation: Activation,
    obs_dim: usize,
    uavs: usize,
    hidden: &[usize],
    actor_uavs: &[u8],
    normalized: bool,
    gain: f32,
) -> Built {
    let input = obs_dim
        + if architecture == Architecture::Shared {
            uavs
        } else {
            0
        };
    let out = if architecture == Architecture::Joint {
        3 * uavs
    } else {
        3
    };
    let mut dims = vec![input];
    dims.extend_from_slice(hidden);
    dims.push(out);
    let actors: Vec<Weights> = (0..actor_uavs.len())
        .map(|i| random_weights(&dims, gain, 0.1 * gain, &mut (100 + i as u64)))
        .collect();
    let mut s = 7;
    let mean: Vec<f32> = (0..obs_dim).map(|_| splitmix(&mut s) * 0.1).collect();
    let inv_std: Vec<f32> = (0..obs_dim).map(|_| 1.0 + splitmix(&mut s).abs()).collect();
    let spec = PolicySpec {
        input: glide::runtime::ActorInput::Observation,
        precision: glide::runtime::Precision::F32,
        architecture,
        activation,
        obs_layout: ObsLayout::Global,
        obs_dim,
        num_uavs: uavs,
        num_targets: ObsLayout::Global.entity_count(obs_dim, uavs).unwrap_or(1),
        num_mines: 0,
        hidden,
        action_scale: 50.0,
        normalization: normalized.then_some(Normalization {
            mean: &mean,
            inv_std: &inv_std,
            clip: 5.0,
        }),
        actors: &[],
    };
    Built {
        bytes: encode(spec, &actors, actor_uavs),
        actors,
        mean: if normalized { mean } else { vec![] },
        inv_std,
    }
}

/// The obvious implementation, with the documented order: bias first, then inputs in order.
fn reference_forward(w: &Weights, x: &[f32], activation: Activation) -> Vec<f32> {
    let mut v = x.to_vec();
    for (l, (weight, bias)) in w.iter().enumerate() {
        let d_out = bias.len();
        let mut y = bias.clone();
        for (i, xi) in v.iter().enumerate() {
            for j in 0..d_out {
                y[j] += xi * weight[i * d_out + j];
            }
        }
        if l + 1 < w.len() {
            for yj in &mut y {
                *yj = match activation {
                    Activation::Relu => {
                        if *yj > 0.0 {
                            *yj
                        } else {
                            0.0
                        }
                    }
                    Activation::Tanh => libm::tanhf(*yj),
                };
            }
        }
        v = y;
    }
    v
}

fn obs(dim: usize, seed: u64) -> Vec<f32> {
    let mut s = seed;
    (0..dim).map(|_| splitmix(&mut s)).collect()
}

#[test]
fn joint_actor_matches_the_reference_bit_for_bit() {
    for activation in [Activation::Relu, Activation::Tanh] {
        let b = build(
            Architecture::Joint,
            activation,
            64,
            4,
            &[256, 256],
            &[255],
            false,
        );
        let policy = Policy::parse(&b.bytes).unwrap();
        let actor = policy.actor_for_uav(2).unwrap();
        assert_eq!(actor.multiply_adds(), 64 * 256 + 256 * 256 + 256 * 12);
        let x = obs(64, 3);
        let mut mean = [0.0f32; 12];
        actor.mean(ObsLayout::Global, &x, &mut mean).unwrap();
        let want = reference_forward(&b.actors[0], &x, activation);
        assert_eq!(
            mean.map(f32::to_bits).to_vec(),
            want.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
        let mut act = [0.0f32; 12];
        actor.act(ObsLayout::Global, &x, &mut act).unwrap();
        for (a, m) in act.iter().zip(&mean) {
            assert_eq!(*a, m.clamp(-1.0, 1.0));
        }
    }
}

#[test]
fn normalization_and_shared_agent_ids() {
    let b = build(
        Architecture::Shared,
        Activation::Relu,
        24,
        3,
        &[32],
        &[255],
        true,
    );
    let policy = Policy::parse(&b.bytes).unwrap();
    let x = obs(24, 9);
    for uav in 0..3 {
        let actor = policy.actor_for_uav(uav).unwrap();
        let mut input: Vec<f32> = x
            .iter()
            .enumerate()
            .map(|(i, o)| ((o - b.mean[i]) * b.inv_std[i]).clamp(-5.0, 5.0))
            .collect();
        input.extend((0..3).map(|k| if k == uav { 1.0 } else { 0.0 }));
        let want = reference_forward(&b.actors[0], &input, Activation::Relu);
        let mut got = [0.0f32; 3];
        actor.mean(ObsLayout::Global, &x, &mut got).unwrap();
        assert_eq!(got.to_vec(), want, "uav {uav}");
    }
    assert_eq!(
        policy.actor_for_uav(3).unwrap_err(),
        InferenceError::NoActorForUav { uav: 3 }
    );
}

/// The names and shapes `Architecture` states are what its files hold.
#[test]
fn architectures_name_themselves_and_state_their_shapes() {
    let names: Vec<_> = Architecture::ALL.iter().map(|a| a.name()).collect();
    assert_eq!(names, ["cglide", "dglide", "dglide-shared"]);
    for a in Architecture::ALL {
        assert_eq!(Architecture::from_name(a.name()), Some(a));
        assert_eq!(a.is_decentralized(), a != Architecture::Joint);
        let uavs: Vec<u8> = match a {
            Architecture::PerUav => (0..3).collect(),
            _ => vec![255],
        };
        let b = build(a, Activation::Relu, 24, 3, &[8], &uavs, false);
        let policy = Policy::parse(&b.bytes).unwrap();
        assert_eq!(policy.num_actors(), a.actor_count(3), "{a}");
        let actor = policy.actor_for_uav(0).unwrap();
        assert_eq!(actor.action_dim(), a.action_dim(3), "{a}");
        assert_eq!(policy.header().input_dim(), a.input_dim(24, 3), "{a}");
    }
    assert_eq!(Architecture::from_name("dglide-separate"), None);
}

#[test]
fn per_uav_files_carry_only_their_actors() {
    let b = build(
        Architecture::PerUav,
        Activation::Relu,
        31,
        4,
        &[16, 16],
        &[2, 0],
        false,
    );
    let policy = Policy::parse(&b.bytes).unwrap();
    assert_eq!(policy.num_actors(), 2);
    let x = obs(31, 1);
    for (file_index, uav) in [(0, 2usize), (1, 0)] {
        let mut got = [0.0f32; 3];
        policy
            .actor_for_uav(uav)
            .unwrap()
            .mean(ObsLayout::Global, &x, &mut got)
            .unwrap();
        assert_eq!(
            got.to_vec(),
            reference_forward(&b.actors[file_index], &x, Activation::Relu)
        );
    }
    assert!(matches!(
        policy.actor_for_uav(1),
        Err(InferenceError::NoActorForUav { uav: 1 })
    ));
}

#[test]
fn batches_equal_single_passes_bit_for_bit() {
    let b = build(
        Architecture::Joint,
        Activation::Tanh,
        41,
        2,
        &[64, 48],
        &[255],
        true,
    );
    let policy = Policy::parse(&b.bytes).unwrap();
    let actor = policy.actor(0).unwrap();
    for batch in [0usize, 1, 3, 4, 6, 9, 64] {
        let xs = obs(41 * batch, batch as u64);
        let mut out = vec![0.0f32; 6 * batch];
        actor.act_batch(ObsLayout::Global, &xs, &mut out).unwrap();
        for (x, o) in xs.chunks_exact(41).zip(out.chunks_exact(6)) {
            let mut single = [0.0f32; 6];
            actor.act(ObsLayout::Global, x, &mut single).unwrap();
            assert_eq!(
                single.map(f32::to_bits).to_vec(),
                o.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
            );
        }
    }
}

#[test]
fn inference_refuses_the_wrong_observation() {
    let b = build(
        Architecture::Joint,
        Activation::Relu,
        10,
        1,
        &[8],
        &[255],
        false,
    );
    let policy = Policy::parse(&b.bytes).unwrap();
    let actor = policy.actor(0).unwrap();
    let mut out = [0.0f32; 3];
    assert_eq!(
        actor.act(ObsLayout::LocalView, &[0.0; 10], &mut out),
        Err(InferenceError::WrongObsLayout {
            expected: ObsLayout::Global,
            got: ObsLayout::LocalView
        })
    );
    assert_eq!(
        actor.act(ObsLayout::Global, &[0.0; 9], &mut out),
        Err(InferenceError::WrongObsLength {
            expected: 10,
            got: 9
        })
    );
    assert_eq!(
        actor.act(ObsLayout::Global, &[0.0; 10], &mut [0.0; 2]),
        Err(InferenceError::WrongOutputLength {
            expected: 3,
            got: 2
        })
    );
    let mut bad = [0.0; 10];
    bad[4] = f32::NAN;
    assert_eq!(
        actor.act(ObsLayout::Global, &bad, &mut out),
        Err(InferenceError::NonFiniteObservation { index: 4 })
    );
    assert_eq!(
        actor.act_batch(ObsLayout::Global, &[0.0; 15], &mut [0.0; 3]),
        Err(InferenceError::WrongObsLength {
            expected: 10,
            got: 15
        })
    );
}

/// A validation row: its name, the error, the change to a good file, and
/// whether the CRC is recomputed after it.
type Row<'a> = (&'a str, FormatError, Box<dyn Fn(&mut Vec<u8>)>, bool);

/// Every row of docs/policy-format.md's validation table, in its order, and
/// files with several defects: the earliest row wins.
#[test]
fn one_error_per_defect() {
    // Joint, 1 UAV, D = 10, H = 1 (width 8), normalized: header 27 bytes
    // (the actor index at 24, T at 25, M at 26), padding 27..28, normalization
    // 28..28 + 4 * 21, then the weights.
    let b = build(
        Architecture::Joint,
        Activation::Relu,
        10,
        1,
        &[8],
        &[255],
        true,
    );
    let good = b.bytes.clone();
    let header: Header = parse_header(&good).unwrap();
    assert_eq!(header.body_offset, 28);
    let (norm, weights) = (28, 28 + 4 * 21);
    // `fix` recomputes the CRC after the change, so that only the intended
    // defects are in the file.
    let with = |f: &dyn Fn(&mut Vec<u8>), fix: bool| {
        let mut v = good.clone();
        f(&mut v);
        if fix && v.len() >= 4 {
            refix_crc(&mut v);
        }
        Policy::parse(&v).map(|_| ()).unwrap_err()
    };
    let f32_at =
        |v: &mut Vec<u8>, at: usize, x: f32| v[at..at + 4].copy_from_slice(&x.to_le_bytes());
    let bad = |field| FormatError::BadField { field };
    let n = good.len();
    let rows: Vec<Row> = vec![
        (
            "3 bytes",
            FormatError::Truncated { needed: 4, got: 3 },
            Box::new(|v| v.truncate(3)),
            false,
        ),
        (
            "magic",
            FormatError::BadMagic,
            Box::new(|v| v[0] = b'X'),
            true,
        ),
        (
            "10 bytes",
            FormatError::Truncated {
                needed: 16,
                got: 10,
            },
            Box::new(|v| v.truncate(10)),
            false,
        ),
        (
            "version",
            FormatError::UnsupportedVersion { found: 4 },
            Box::new(|v| v[4] = 4),
            true,
        ),
        (
            "version 0",
            FormatError::UnsupportedVersion { found: 0 },
            Box::new(|v| v[4] = 0),
            true,
        ),
        (
            "architecture",
            FormatError::BadArchitecture { found: 9 },
            Box::new(|v| v[6] = 9),
            true,
        ),
        (
            "activation",
            FormatError::BadActivation { found: 0 },
            Box::new(|v| v[7] = 0),
            true,
        ),
        (
            "layout",
            FormatError::BadObsLayout { found: 7 },
            Box::new(|v| v[8] = 7),
            true,
        ),
        (
            "obs_dim 0",
            bad("obs_dim"),
            Box::new(|v| v[10..12].copy_from_slice(&[0, 0])),
            true,
        ),
        ("0 UAVs", bad("num_uavs"), Box::new(|v| v[12] = 0), true),
        ("255 UAVs", bad("num_uavs"), Box::new(|v| v[12] = 255), true),
        ("0 actors", bad("num_actors"), Box::new(|v| v[13] = 0), true),
        (
            "33 actors",
            FormatError::TooMany {
                field: "actors",
                count: 33,
                max: 32,
            },
            Box::new(|v| v[13] = 33),
            true,
        ),
        (
            "0 hidden",
            bad("hidden_layers"),
            Box::new(|v| v[14] = 0),
            true,
        ),
        (
            "5 hidden",
            FormatError::TooMany {
                field: "hidden layers",
                count: 5,
                max: 4,
            },
            Box::new(|v| v[14] = 5),
            true,
        ),
        ("flags", bad("flags"), Box::new(|v| v[15] |= 8), true),
        (
            "20 bytes",
            FormatError::Truncated {
                needed: 27,
                got: 20,
            },
            Box::new(|v| v.truncate(20)),
            false,
        ),
        (
            "26 bytes: the counts cut off",
            FormatError::Truncated {
                needed: 27,
                got: 26,
            },
            Box::new(|v| v.truncate(26)),
            false,
        ),
        (
            "27 bytes",
            FormatError::Truncated {
                needed: 28,
                got: 27,
            },
            Box::new(|v| v.truncate(27)),
            false,
        ),
        (
            "width 0",
            bad("hidden width"),
            Box::new(|v| v[16..18].copy_from_slice(&[0, 0])),
            true,
        ),
        (
            "scale",
            bad("action_scale"),
            Box::new(move |v| f32_at(v, 20, -1.0)),
            true,
        ),
        (
            "scale NaN",
            bad("action_scale"),
            Box::new(move |v| f32_at(v, 20, f32::NAN)),
            true,
        ),
        (
            "0 targets",
            bad("num_targets"),
            Box::new(|v| v[25] = 0),
            true,
        ),
        ("padding", bad("padding"), Box::new(|v| v[27] = 1), true),
        (
            "action_dim",
            bad("action_dim"),
            Box::new(|v| v[18] = 4),
            true,
        ),
        (
            "obs_dim formula",
            bad("obs_dim"),
            Box::new(|v| v[10] = 11),
            true,
        ),
        (
            "obs_dim against the counts",
            bad("obs_dim"),
            Box::new(|v| v[26] = 1),
            true,
        ),
        (
            "joint actor index",
            bad("actors"),
            Box::new(|v| v[24] = 0),
            true,
        ),
        (
            "too wide",
            FormatError::LayerTooWide {
                layer: 1,
                width: 600,
                max: 512,
            },
            Box::new(|v| v[16..18].copy_from_slice(&600u16.to_le_bytes())),
            true,
        ),
        (
            "short body",
            FormatError::Truncated {
                needed: n,
                got: n - 8,
            },
            Box::new(move |v| v.truncate(n - 8)),
            false,
        ),
        (
            "long body",
            FormatError::SizeMismatch {
                declared: n,
                got: n + 1,
            },
            Box::new(|v| v.push(0)),
            false,
        ),
        (
            "checksum",
            FormatError::Checksum {
                stored: 0,
                computed: 0,
            },
            Box::new(move |v| v[weights] ^= 1),
            false,
        ),
        (
            "infinite weight",
            FormatError::NonFiniteWeight {
                offset: weights + 8,
            },
            Box::new(move |v| f32_at(v, weights + 8, f32::INFINITY)),
            true,
        ),
        (
            "NaN mean",
            FormatError::NonFiniteWeight { offset: norm },
            Box::new(move |v| f32_at(v, norm, f32::NAN)),
            true,
        ),
        (
            "inverse std 0",
            bad("normalization inverse std"),
            Box::new(move |v| f32_at(v, norm + 40, 0.0)),
            true,
        ),
        (
            "inverse std < 0",
            bad("normalization inverse std"),
            Box::new(move |v| f32_at(v, norm + 76, -2.0)),
            true,
        ),
        (
            "clip < 0",
            bad("normalization clip"),
            Box::new(move |v| f32_at(v, norm + 80, -1.0)),
            true,
        ),
    ];
    for (what, want, change, fix) in &rows {
        let got = with(change.as_ref(), *fix);
        match want {
            // The CRCs of a corrupted file are whatever they are.
            FormatError::Checksum { .. } => {
                assert!(
                    matches!(got, FormatError::Checksum { .. }),
                    "{what}: {got:?}"
                )
            }
            _ => assert_eq!(&got, want, "{what}"),
        }
    }
    // Several defects: the earliest row of the table wins.
    let row = |name: &str| rows.iter().position(|r| r.0 == name).unwrap();
    let both = |a: usize, b: usize| {
        let (fa, fb) = (&rows[a].2, &rows[b].2);
        let fix = rows[a].3 && rows[b].3;
        (
            with(
                &|v| {
                    fb(v);
                    fa(v)
                },
                fix,
            ),
            rows[a].1,
        )
    };
    for (a, b) in [
        ("magic", "version"),
        ("version", "architecture"),
        ("33 actors", "0 hidden"),
        ("5 hidden", "flags"),
        ("20 bytes", "width 0"), // truncation of the variable header before its values
        ("0 targets", "padding"),
        ("padding", "action_dim"),
        ("action_dim", "too wide"), // action dimension before the widths
        ("obs_dim formula", "joint actor index"),
        ("obs_dim against the counts", "joint actor index"),
        ("infinite weight", "inverse std 0"), // non-finite values before the normalization rules
        ("inverse std 0", "clip < 0"),
    ] {
        let (a, b) = (row(a), row(b));
        let (got, want) = both(a, b);
        assert_eq!(got, want, "{} with {}", rows[a].0, rows[b].0);
    }
    assert!(
        matches!(
            with(
                &|v| {
                    f32_at(v, weights + 8, f32::INFINITY);
                },
                false
            ),
            FormatError::Checksum { .. }
        ),
        "the CRC before the values"
    );
    // Per-UAV actor indices: out of range, repeated, more actors than UAVs.
    let per_uav = build(
        Architecture::PerUav,
        Activation::Relu,
        24,
        3,
        &[8],
        &[1, 2],
        false,
    );
    let at = 16 + 2 + 2 + 4; // the two index bytes
    for (change, field) in [([3u8, 2u8], "actor uav index"), ([1, 1], "actor uav index")] {
        let mut v = per_uav.bytes.clone();
        v[at..at + 2].copy_from_slice(&change);
        refix_crc(&mut v);
        assert_eq!(Policy::parse(&v).map(|_| ()).unwrap_err(), bad(field));
    }
    let mut v = per_uav.bytes.clone();
    // Row 17 for a shared file: two actors, or an index other than 255.
    let shared = build(
        Architecture::Shared,
        Activation::Relu,
        24,
        3,
        &[8],
        &[255],
        false,
    );
    // Two actors: the second index takes T's byte, T and M the next two (the
    // body still starts at 28).
    for change in [&[(13, 2u8), (25, 255), (26, 1), (27, 0)][..], &[(24, 0u8)]] {
        let mut one = shared.bytes.clone();
        for &(at, value) in change {
            one[at] = value;
        }
        let at = change[0].0;
        refix_crc(&mut one);
        assert_eq!(
            Policy::parse(&one).map(|_| ()).unwrap_err(),
            bad("actors"),
            "byte {at}"
        );
    }
    // Row 19 for layer 0: an observation of 514 values (3 * 169 + 7, T = 169) is too wide.
    let mut wide = good.clone();
    wide[10..12].copy_from_slice(&514u16.to_le_bytes());
    wide[25] = 169;
    assert!(matches!(
        Policy::parse(&wide).map(|_| ()).unwrap_err(),
        FormatError::LayerTooWide {
            layer: 0,
            width: 514,
            ..
        }
    ));
    // One UAV and two actors; obs_dim 22 = 15 + 7 fits one UAV with T = 5
    // (the byte after the two indices).
    v[12] = 1;
    v[10] = 22;
    v[26] = 5;
    refix_crc(&mut v);
    assert_eq!(Policy::parse(&v).map(|_| ()).unwrap_err(), bad("actors"));
    // The encoder refuses inconsistent specs.
    let w = vec![0.0f32; 10 * 8];
    let layers = [
        LayerSpec {
            weight: &w,
            bias: &[0.0; 8],
        },
        LayerSpec {
            weight: &[0.0; 8],
            bias: &[0.0; 3],
        },
    ];
    let spec = PolicySpec {
        input: glide::runtime::ActorInput::Observation,
        precision: glide::runtime::Precision::F32,
        architecture: Architecture::Joint,
        activation: Activation::Relu,
        obs_layout: ObsLayout::Global,
        obs_dim: 10,
        num_uavs: 1,
        num_targets: 1,
        num_mines: 0,
        hidden: &[8],
        action_scale: 1.0,
        normalization: None,
        actors: &[ActorSpec {
            uav: 255,
            layers: &layers,
        }],
    };
    assert_eq!(
        spec.encode(&mut vec![0u8; spec.encoded_len().unwrap()]),
        Err(EncodeError::WrongLength {
            what: "layer weight",
            expected: 24,
            got: 8
        })
    );
}

/// Observations of about 3e38 overflow a hidden layer to infinity and the
/// output to NaN, which a clip to [-1, 1] would let through.
#[test]
fn extreme_observations_are_an_error_not_a_nan_action() {
    let b = build(
        Architecture::Joint,
        Activation::Relu,
        17,
        2,
        &[16, 16],
        &[255],
        false,
    );
    let policy = Policy::parse(&b.bytes).unwrap();
    let actor = policy.actor(0).unwrap();
    for v in [3e38f32, f32::MAX] {
        let x = vec![v; 17];
        let mut out = vec![0.5f32; 6];
        let err = actor.act(ObsLayout::Global, &x, &mut out).unwrap_err();
        assert!(
            matches!(err, InferenceError::NonFiniteOutput { .. }),
            "{err:?}"
        );
        assert_eq!(out, vec![0.0; 6], "no half-valid action survives");
        let mut batch = vec![0.5f32; 12];
        let xs = [obs(17, 1), x].concat();
        let err = actor
            .act_batch(ObsLayout::Global, &xs, &mut batch)
            .unwrap_err();
        assert!(
            matches!(err, InferenceError::NonFiniteOutput { .. }),
            "{err:?}"
        );
        assert_eq!(batch, vec![0.0; 12]);
    }
}

/// A NaN made inside the network (inf + -inf in a hidden sum) is not hidden
/// by the ReLU: it reaches the outputs and the call fails (before, the ReLU
/// made it 0 and the actor returned its output biases as a valid action).
#[test]
fn a_nan_inside_the_network_is_an_error_not_the_output_bias() {
    // N = 1, T = 1, M = 0: a global observation of 10 values.
    let mut w0 = vec![0.0f32; 10];
    w0[0] = 3e38;
    w0[1] = -3e38;
    let actors: Vec<Weights> = vec![vec![(w0, vec![0.0]), (vec![1.0; 3], vec![0.5; 3])]];
    let spec = PolicySpec {
        input: glide::runtime::ActorInput::Observation,
        precision: glide::runtime::Precision::F32,
        architecture: Architecture::Joint,
        activation: Activation::Relu,
        obs_layout: ObsLayout::Global,
        obs_dim: 10,
        num_uavs: 1,
        num_targets: 1,
        num_mines: 0,
        hidden: &[1],
        action_scale: 50.0,
        normalization: None,
        actors: &[],
    };
    let bytes = encode(spec, &actors, &[255]);
    let policy = Policy::parse(&bytes).unwrap();
    let actor = policy.actor(0).unwrap();
    // 10 * 3e38 = inf and 10 * -3e38 = -inf: their sum is NaN.
    let x = [10.0f32; 10];
    let mut out = [0.25f32; 3];
    let err = actor.act(ObsLayout::Global, &x, &mut out).unwrap_err();
    assert!(
        matches!(err, InferenceError::NonFiniteOutput { .. }),
        "{err:?}"
    );
    let mut batch = [0.25f32; 6];
    let xs = [[1.0f32; 10], x].concat();
    let err = actor
        .act_batch(ObsLayout::Global, &xs, &mut batch)
        .unwrap_err();
    assert!(
        matches!(err, InferenceError::NonFiniteOutput { .. }),
        "{err:?}"
    );
    // A finite hidden sum still flies: 1 * 3e38 - 1 * 3e38 = 0, the bias.
    actor.act(ObsLayout::Global, &[1.0; 10], &mut out).unwrap();
    assert_eq!(out, [0.5; 3]);
}

/// Any finite f32: every sign, exponent and subnormal.
fn finite_f32() -> impl Strategy<Value = f32> {
    prop::num::f32::NORMAL | prop::num::f32::SUBNORMAL | prop::num::f32::ZERO
}

proptest! {
    /// The runtime's promise to flight software: whatever finite observation
    /// and whatever weights a file may hold, an action is finite and in
    /// [-1, 1], or the call is an error (and writes no action).
    #[test]
    fn every_action_is_finite_and_in_range_or_an_error(
        x in prop::collection::vec(finite_f32(), 4 * 17),
        gain_exp in -20i32..=38,
        architecture in prop::sample::select(Architecture::ALL.to_vec()),
        normalized in any::<bool>(),
    ) {
        let gain = 10f32.powi(gain_exp);
        prop_assume!(gain.is_finite());
        let uavs: Vec<u8> = match architecture {
            Architecture::PerUav => vec![0, 1],
            _ => vec![255],
        };
        let b = build_with_gain(architecture, Activation::Relu, 17, 2, &[8, 8], &uavs, normalized, gain);
        let Ok(policy) = Policy::parse(&b.bytes) else {
            // Weights that do not fit the file (non-finite) are refused at parse.
            return Ok(());
        };
        let actor = policy.actor_for_uav(0).unwrap();
        let da = actor.action_dim();
        let mut out = vec![0.0f32; da];
        match actor.act(ObsLayout::Global, &x[..17], &mut out) {
            Ok(()) => prop_assert!(out.iter().all(|v| v.is_finite() && (-1.0..=1.0).contains(v)), "{out:?}"),
            Err(e) => {
                prop_assert!(matches!(e, InferenceError::NonFiniteOutput { .. }), "{e:?}");
                prop_assert!(out.iter().all(|&v| v == 0.0));
            }
        }
        let mut batch = vec![0.0f32; 4 * da];
        match actor.act_batch(ObsLayout::Global, &x, &mut batch) {
            Ok(()) => prop_assert!(batch.iter().all(|v| v.is_finite() && (-1.0..=1.0).contains(v))),
            Err(e) => prop_assert!(matches!(e, InferenceError::NonFiniteOutput { .. }), "{e:?}"),
        }
    }

    #[test]
    fn random_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..512)) {
        let _ = Policy::parse(&bytes);
        let mut framed = b"GLPF\x01\x00".to_vec();
        framed.extend_from_slice(&bytes);
        if let Ok(p) = Policy::parse(&framed) {
            // Only a file with a valid CRC can parse.
            prop_assert_eq!(&crc32(&framed[..framed.len() - 4]).to_le_bytes()[..], &framed[framed.len() - 4..]);
            let _ = p.actor(0);
        }
    }

    #[test]
    fn mutated_files_are_refused_or_run(
        flips in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..5),
        fix_crc in any::<bool>(),
        cut in prop::option::of(any::<prop::sample::Index>()),
    ) {
        let b = build(Architecture::PerUav, Activation::Relu, 24, 3, &[8, 6], &[1, 2], true);
        let mut v = b.bytes.clone();
        for (at, x) in flips {
            let i = at.index(v.len());
            v[i] ^= x;
        }
        if let Some(c) = cut {
            v.truncate(c.index(v.len()));
        }
        if fix_crc && v.len() >= 4 {
            refix_crc(&mut v);
        }
        if let Ok(p) = Policy::parse(&v) {
            // Whatever parsed must run without panicking.
            for uav in 0..4 {
                if let Ok(actor) = p.actor_for_uav(uav) {
                    let x = vec![0.5f32; actor.obs_dim()];
                    let mut out = vec![0.0f32; actor.action_dim()];
                    let _ = actor.act(p.obs_layout(), &x, &mut out);
                    let _ = actor.act_batch(p.obs_layout(), &x, &mut out);
                }
            }
        }
    }
}

/// Whether this CPU has what `isa`'s kernels are compiled for, asked of the
/// CPU here rather than of the runtime, whose answer the test checks.
fn cpu_has(isa: glide::runtime::Isa) -> bool {
    use glide::runtime::Isa;
    match isa {
        Isa::Portable => true,
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => std::arch::is_x86_feature_detected!("avx2"),
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => std::arch::is_x86_feature_detected!("avx512f"),
        #[cfg(target_arch = "aarch64")]
        Isa::Neon => std::arch::is_aarch64_feature_detected!("neon"),
        #[allow(unreachable_patterns)]
        _ => false,
    }
}

/// Every instruction set this CPU has gives the portable kernel's bits, one
/// observation at a time and in batches; every one it lacks is refused with
/// `UnavailableIsa` (not run as portable code under its name). Prints which
/// sets were compared: on a CPU without AVX-512 that set is refused, not compared.
#[test]
fn every_instruction_set_gives_the_same_bits() {
    use glide::runtime::{InferenceError, Isa};
    let (mut compared, mut refused) = (Vec::new(), Vec::new());
    for activation in [Activation::Relu, Activation::Tanh] {
        let b = build(
            Architecture::Joint,
            activation,
            61,
            4,
            &[256, 200],
            &[255],
            true,
        );
        let policy = Policy::parse(&b.bytes).unwrap();
        let actor = policy.actor(0).unwrap();
        let xs = obs(61 * 11, 5);
        let mut want = vec![0.0f32; 12 * 11];
        actor
            .mean_batch_on(Isa::Portable, ObsLayout::Global, &xs, &mut want)
            .unwrap();
        for isa in Isa::ALL {
            let mut got = vec![0.0f32; 12 * 11];
            let batch = actor.mean_batch_on(isa, ObsLayout::Global, &xs, &mut got);
            let mut one = [0.0f32; 12];
            let single = actor.mean_on(isa, ObsLayout::Global, &xs[..61], &mut one);
            if !cpu_has(isa) {
                let refusal = Err(InferenceError::UnavailableIsa { isa });
                assert_eq!(batch, refusal, "{isa:?} batch on a CPU without it");
                assert_eq!(single, refusal, "{isa:?} single on a CPU without it");
                if !refused.contains(&isa) {
                    refused.push(isa);
                }
                continue;
            }
            batch.unwrap();
            assert_eq!(bits(&got), bits(&want), "{isa:?} batch");
            for (x, w) in xs.chunks_exact(61).zip(want.chunks_exact(12)) {
                actor.mean_on(isa, ObsLayout::Global, x, &mut one).unwrap();
                assert_eq!(bits(&one), bits(w), "{isa:?} single");
            }
            if !compared.contains(&isa) {
                compared.push(isa);
            }
        }
    }
    println!(
        "compared with the portable kernel, bit for bit: {compared:?}; \
         not on this CPU, refused with UnavailableIsa: {refused:?}"
    );
}

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// `w` (row-major, `d_out` columns) as an int8 file holds it: per column
/// `s = max |w| / 127`, each weight `round(w / s)` (0 where `s = 0`);
/// computed here independently of the encoder. Returns (q as f32, s).
fn quantized(w: &[f32], d_out: usize) -> (Vec<f32>, Vec<f32>) {
    let d_in = w.len() / d_out;
    let s: Vec<f32> = (0..d_out)
        .map(|j| {
            (0..d_in)
                .map(|i| w[i * d_out + j].abs())
                .fold(0.0f32, f32::max)
                / 127.0
        })
        .collect();
    let q = w
        .iter()
        .enumerate()
        .map(|(k, &v)| {
            let sj = s[k % d_out];
            if sj > 0.0 {
                (v / sj).round().clamp(-127.0, 127.0)
            } else {
                0.0
            }
        })
        .collect();
    (q, s)
}

/// The int8 forward pass as docs/policy-format.md states it: each output
/// sums `x[i] * q[i][j]` from 0 in input order, then is `b[j] + s[j] * sum`.
fn int8_reference_forward(w: &Weights, x: &[f32]) -> Vec<f32> {
    let mut v = x.to_vec();
    for (l, (weight, bias)) in w.iter().enumerate() {
        let d_out = bias.len();
        let (q, s) = quantized(weight, d_out);
        let mut y = vec![0.0f32; d_out];
        for (i, xi) in v.iter().enumerate() {
            for j in 0..d_out {
                y[j] += xi * q[i * d_out + j];
            }
        }
        for j in 0..d_out {
            y[j] = bias[j] + s[j] * y[j];
            if l + 1 < w.len() && y[j] <= 0.0 {
                y[j] = 0.0;
            }
        }
        v = y;
    }
    v
}

/// The file of one joint actor (`dim` inputs, 2 UAVs, ReLU, no
/// normalization) with `weights` at `precision`, or the encoder's refusal.
fn joint_encoding(
    precision: glide::runtime::Precision,
    dim: usize,
    hidden: &[usize],
    weights: &Weights,
) -> Result<Vec<u8>, EncodeError> {
    let layers: Vec<LayerSpec> = weights
        .iter()
        .map(|(w, b)| LayerSpec { weight: w, bias: b })
        .collect();
    let spec = PolicySpec {
        input: glide::runtime::ActorInput::Observation,
        precision,
        architecture: Architecture::Joint,
        activation: Activation::Relu,
        obs_layout: ObsLayout::Global,
        obs_dim: dim,
        num_uavs: 2,
        num_targets: ObsLayout::Global.entity_count(dim, 2).unwrap_or(1),
        num_mines: 0,
        hidden,
        action_scale: 50.0,
        normalization: None,
        actors: &[ActorSpec {
            uav: 255,
            layers: &layers,
        }],
    };
    let mut out = vec![0u8; spec.encoded_len()?];
    let n = spec.encode(&mut out)?;
    out.truncate(n);
    Ok(out)
}

/// [`joint_encoding`] of valid weights.
fn joint_file(
    precision: glide::runtime::Precision,
    dim: usize,
    hidden: &[usize],
    weights: &Weights,
) -> Vec<u8> {
    joint_encoding(precision, dim, hidden, weights).unwrap()
}

#[test]
fn int8_files_run_their_stated_arithmetic_bit_for_bit() {
    use glide::runtime::{Isa, Precision};
    let (dim, hidden) = (17usize, [24usize, 20]);
    let mut state = 3u64;
    let weights = random_weights(&[dim, hidden[0], hidden[1], 6], 1.0, 0.1, &mut state);
    let encode = |precision| joint_file(precision, dim, &hidden, &weights);
    let (f32_bytes, int8_bytes) = (encode(Precision::F32), encode(Precision::Int8));
    // One byte per weight instead of four, plus one f32 scale per output
    // column (none of these layers needs padding).
    let (n_weights, n_columns) = (17 * 24 + 24 * 20 + 20 * 6, 24 + 20 + 6);
    assert_eq!(
        int8_bytes.len(),
        f32_bytes.len() - 3 * n_weights + 4 * n_columns
    );
    let policy = Policy::parse(&int8_bytes).unwrap();
    assert_eq!(policy.header().precision, Precision::Int8);
    let actor = policy.actor(0).unwrap();
    let xs = obs(dim * 9, 4);
    let mut batch = vec![0.0f32; 6 * 9];
    actor
        .mean_batch(ObsLayout::Global, &xs, &mut batch)
        .unwrap();
    for (x, b) in xs.chunks_exact(dim).zip(batch.chunks_exact(6)) {
        let want = int8_reference_forward(&weights, x);
        for isa in Isa::ALL.into_iter().filter(|&i| cpu_has(i)) {
            let mut got = [0.0f32; 6];
            actor.mean_on(isa, ObsLayout::Global, x, &mut got).unwrap();
            assert_eq!(bits(&got), bits(&want), "{isa:?}");
        }
        assert_eq!(bits(b), bits(&want), "batch");
    }
    // The int8 checks: weight padding must be zero, scales finite; a NaN
    // weight is refused by the encoder rather than rounded to 0.
    // Every layer here holds a multiple of 4 int8 weights (408, 480, 120), so
    // the output layer's scales start right after its weights.
    let h = policy.header();
    let last = h.body_offset + h.layer_bytes(0) + h.layer_bytes(1);
    let scale_at = last + hidden[1] * 6;
    let mut v = int8_bytes.clone();
    v[scale_at..scale_at + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    refix_crc(&mut v);
    assert_eq!(
        Policy::parse(&v).map(|_| ()).unwrap_err(),
        FormatError::NonFiniteWeight { offset: scale_at }
    );
    let mut nan = weights.clone();
    nan[0].0[3] = f32::NAN;
    assert!(matches!(
        joint_encoding(Precision::Int8, dim, &hidden, &nan),
        Err(EncodeError::Invalid(FormatError::NonFiniteWeight { .. }))
    ));
}

/// The int8 forward pass with int16 activations as docs/policy-format.md
/// states it, written independently of the runtime: per layer, `m = max |x|`,
/// `x_q = round(x * (32767 / m))` (ties to even; all 0 where `32767 / m`
/// is not finite, the step then 0), the exact integer sums (in i64 here, in
/// input order), then `y = b + (s * (m / 32767)) * f32(sum)`.
fn int8_act16_reference_forward(w: &Weights, x: &[f32]) -> Vec<f32> {
    let mut v = x.to_vec();
    for (l, (weight, bias)) in w.iter().enumerate() {
        let d_out = bias.len();
        let (q, s) = quantized(weight, d_out);
        let m = v.iter().map(|a| a.abs()).fold(0.0f32, f32::max);
        let r = 32767.0 / m;
        let (xq, t): (Vec<i64>, f32) = if r.is_finite() {
            (
                v.iter()
                    .map(|&a| (a * r).round_ties_even() as i64)
                    .collect(),
                m / 32767.0,
            )
        } else {
            (vec![0; v.len()], 0.0)
        };
        let y: Vec<f32> = (0..d_out)
            .map(|j| {
                let sum: i64 = (0..v.len()).map(|i| xq[i] * q[i * d_out + j] as i64).sum();
                let y = bias[j] + (s[j] * t) * sum as f32;
                if l + 1 < w.len() && y <= 0.0 { 0.0 } else { y }
            })
            .collect();
        v = y;
    }
    v
}

/// Int8 weights with int16 activations: the stated arithmetic bit for bit on
/// every instruction set and in batches, widths that are not multiples of 4
/// (row padding), a non-zero padding byte refused, and flag bits 1 and 2
/// together refused.
#[test]
fn int8_act16_files_run_their_stated_arithmetic_bit_for_bit() {
    use glide::runtime::{Isa, Precision};
    let (dim, hidden) = (17usize, [24usize, 21]);
    let mut state = 5u64;
    let weights = random_weights(&[dim, hidden[0], hidden[1], 6], 1.0, 0.1, &mut state);
    let bytes = joint_file(Precision::Int8Act16, dim, &hidden, &weights);
    let policy = Policy::parse(&bytes).unwrap();
    let h = policy.header();
    assert_eq!(h.precision, Precision::Int8Act16);
    // Rows of 20, 24 and 24 bytes (17, 24 and 21 inputs, padded to words).
    assert_eq!(h.layer_bytes(0), 20 * 24 + 8 * 24);
    assert_eq!(h.layer_bytes(2), 24 * 6 + 8 * 6);
    let actor = policy.actor(0).unwrap();
    let mut xs = obs(dim * 9, 6);
    xs[dim..2 * dim].fill(0.0); // an all-zero input: the step is 0
    xs[2 * dim] = 1e-36; // r = 32767 / m overflows: quantized to 0
    let mut batch = vec![0.0f32; 6 * 9];
    actor
        .mean_batch(ObsLayout::Global, &xs, &mut batch)
        .unwrap();
    let mut compared = Vec::new();
    for (x, b) in xs.chunks_exact(dim).zip(batch.chunks_exact(6)) {
        let want = int8_act16_reference_forward(&weights, x);
        for isa in Isa::ALL.into_iter().filter(|&i| cpu_has(i)) {
            let mut got = [0.0f32; 6];
            actor.mean_on(isa, ObsLayout::Global, x, &mut got).unwrap();
            assert_eq!(bits(&got), bits(&want), "{isa:?}");
            if !compared.contains(&isa) {
                compared.push(isa);
            }
        }
        assert_eq!(bits(b), bits(&want), "batch");
    }
    println!("int8-act16 compared with the reference on {compared:?}");
    // Row 0 of layer 0: 17 weights, then 3 zero bytes.
    let at = h.body_offset + 17;
    assert_eq!(&bytes[at..at + 3], &[0, 0, 0]);
    let mut v = bytes.clone();
    v[at + 2] = 1;
    refix_crc(&mut v);
    assert_eq!(
        Policy::parse(&v).map(|_| ()).unwrap_err(),
        FormatError::BadField {
            field: "weight padding"
        }
    );
    let mut v = bytes.clone();
    v[15] |= 2;
    refix_crc(&mut v);
    assert_eq!(
        Policy::parse(&v).map(|_| ()).unwrap_err(),
        FormatError::BadField { field: "flags" }
    );
}

/// An int8 layer whose weights do not fill a multiple of 4 bytes is padded
/// with zeros, and a non-zero padding byte is refused.
#[test]
fn int8_weight_padding_must_be_zero() {
    use glide::runtime::Precision;
    let mut state = 9u64;
    // 10 inputs x 3 hidden = 30 weights: 2 bytes of padding.
    let weights = random_weights(&[10, 3, 3], 1.0, 0.1, &mut state);
    let layers: Vec<LayerSpec> = weights
        .iter()
        .map(|(w, b)| LayerSpec { weight: w, bias: b })
        .collect();
    let spec = PolicySpec {
        input: glide::runtime::ActorInput::Observation,
        precision: Precision::Int8,
        architecture: Architecture::Joint,
        activation: Activation::Relu,
        obs_layout: ObsLayout::Global,
        obs_dim: 10,
        num_uavs: 1,
        num_targets: 1,
        num_mines: 0,
        hidden: &[3],
        action_scale: 1.0,
        normalization: None,
        actors: &[ActorSpec {
            uav: 255,
            layers: &layers,
        }],
    };
    let mut bytes = vec![0u8; spec.encoded_len().unwrap()];
    let n = spec.encode(&mut bytes).unwrap();
    bytes.truncate(n);
    let policy = Policy::parse(&bytes).unwrap();
    let at = policy.header().body_offset + 30;
    assert_eq!(&bytes[at..at + 2], &[0, 0]);
    bytes[at + 1] = 1;
    refix_crc(&mut bytes);
    assert_eq!(
        Policy::parse(&bytes).map(|_| ()).unwrap_err(),
        FormatError::BadField {
            field: "weight padding"
        }
    );
}

/// `MAX_FILE_LEN` bounds every file the parser accepts: the largest f32 spec
/// the limits allow (32 per-UAV actors over 509 inputs, four hidden layers of
/// `MAX_WIDTH`, normalization) encodes within it; an int8 layer is smaller
/// than the f32 one (a byte, not four, per weight, plus 4 of scale per column).
#[test]
fn the_largest_valid_policy_fits_max_file_len() {
    use glide::runtime::{MAX_ACTORS, MAX_FILE_LEN, MAX_HIDDEN_LAYERS, MAX_WIDTH};
    // N = 32 UAVs, 3T + 3M = 285: the global observation 285 + 7 * 32 = 509.
    let hidden = vec![MAX_WIDTH; MAX_HIDDEN_LAYERS];
    let uavs: Vec<u8> = (0..MAX_ACTORS as u8).collect();
    let b = build(
        Architecture::PerUav,
        Activation::Relu,
        509,
        MAX_ACTORS,
        &hidden,
        &uavs,
        true,
    );
    Policy::parse(&b.bytes).expect("the largest spec is valid");
    assert!(
        b.bytes.len() <= MAX_FILE_LEN,
        "{} > {MAX_FILE_LEN}",
        b.bytes.len()
    );
    println!(
        "largest valid policy built: {} of {MAX_FILE_LEN} bytes",
        b.bytes.len()
    );
}

/// `bytes` (a version 2 file) as format version 1 wrote it: without the T and
/// M bytes after the actor indices, padded again, its CRC recomputed.
fn as_version_1(bytes: &[u8]) -> Vec<u8> {
    let h = parse_header(bytes).unwrap();
    let end = h.counts_offset();
    let mut v = bytes[..end].to_vec();
    v[4..6].copy_from_slice(&1u16.to_le_bytes());
    v.resize(end.next_multiple_of(4), 0);
    v.extend_from_slice(&bytes[h.body_offset..]);
    refix_crc(&mut v);
    v
}

/// Version 1 files are still read (without the counts, the same actors), and
/// `upgrade_v1` turns one into exactly the file the encoder writes today.
#[test]
fn version_1_files_are_read_and_upgraded() {
    use glide::runtime::format::{EntityCounts, upgrade_v1};
    // Per-UAV, 2 UAVs, a local view of 3T + 3M + 14 + 1 with T = 3, M = 2:
    // the counts in the encoder's file, none in version 1's.
    let s = glide::kernel::Scenario::paper().with_counts(2, 2, 3);
    let obs_dim = s.local_obs_dim();
    let dims = [obs_dim, 16, 3];
    let actors: Vec<Weights> = (0..2)
        .map(|k| random_weights(&dims, 1.0, 0.1, &mut (7 + k as u64)))
        .collect();
    for hidden_actors in [&[0u8, 1][..], &[1]] {
        let spec = PolicySpec {
            input: glide::runtime::ActorInput::Observation,
            precision: glide::runtime::Precision::F32,
            architecture: Architecture::PerUav,
            activation: Activation::Tanh,
            obs_layout: ObsLayout::LocalView,
            obs_dim,
            num_uavs: 2,
            num_targets: 3,
            num_mines: 2,
            hidden: &[16],
            action_scale: 50.0,
            normalization: None,
            actors: &[],
        };
        let v2 = encode(spec, &actors[..hidden_actors.len()], hidden_actors);
        let h2 = parse_header(&v2).unwrap();
        assert_eq!(
            (h2.version, h2.entities),
            (
                2,
                Some(EntityCounts {
                    targets: 3,
                    mines: 2
                })
            )
        );
        let v1 = as_version_1(&v2);
        let p1 = Policy::parse(&v1).expect("a version 1 file is read");
        let h1 = p1.header();
        assert_eq!((h1.version, h1.entities), (1, None));
        let p2 = Policy::parse(&v2).unwrap();
        let obs: Vec<f32> = (0..obs_dim).map(|k| (k as f32 * 0.37).sin()).collect();
        for &uav in hidden_actors {
            let (mut a, mut b) = ([0.0f32; 3], [0.0f32; 3]);
            p1.actor_for_uav(uav as usize)
                .unwrap()
                .mean(ObsLayout::LocalView, &obs, &mut a)
                .unwrap();
            p2.actor_for_uav(uav as usize)
                .unwrap()
                .mean(ObsLayout::LocalView, &obs, &mut b)
                .unwrap();
            assert_eq!(a.map(f32::to_bits), b.map(f32::to_bits));
        }
        let mut out = vec![0u8; v2.len()];
        assert_eq!(upgrade_v1(&v1, 3, 2, &mut out), Ok(v2.len()));
        assert_eq!(out, v2, "the upgrade writes the encoder's bytes");
        // Refusals: counts the dimension cannot have, a version 2 file, a short buffer.
        let bad = |field| Err(EncodeError::Invalid(FormatError::BadField { field }));
        assert_eq!(upgrade_v1(&v1, 2, 2, &mut out), bad("obs_dim"));
        assert_eq!(upgrade_v1(&v1, 0, 5, &mut out), bad("num_targets"));
        assert_eq!(upgrade_v1(&v1, 3, 256, &mut out), bad("num_mines"));
        assert_eq!(
            upgrade_v1(&v2, 3, 2, &mut out),
            Err(EncodeError::Invalid(FormatError::UnsupportedVersion {
                found: 2
            }))
        );
        assert_eq!(
            upgrade_v1(&v1, 3, 2, &mut out[..v2.len() - 1]),
            Err(EncodeError::BufferTooSmall {
                needed: v2.len(),
                capacity: v2.len() - 1
            })
        );
    }
}

/// `Policy::check_scenario`: the mission block, then N, T and M as the file
/// records them, then the length; a version 1 file tells only T + M.
#[test]
fn a_policy_refuses_a_scenario_it_was_not_made_for() {
    use glide::kernel::Scenario;
    use glide::pilot::scenario_shape;
    let made_for = Scenario::paper_mission(); // 4 UAVs, 4 mines, 4 targets
    let obs_dim = made_for.local_obs_dim();
    let actors = vec![random_weights(&[obs_dim + 4, 8, 3], 1.0, 0.1, &mut 3)];
    let spec = PolicySpec {
        input: glide::runtime::ActorInput::Observation,
        precision: glide::runtime::Precision::F32,
        architecture: Architecture::Shared,
        activation: Activation::Relu,
        obs_layout: ObsLayout::LocalViewMission,
        obs_dim,
        num_uavs: 4,
        num_targets: 4,
        num_mines: 4,
        hidden: &[8],
        action_scale: 50.0,
        normalization: None,
        actors: &[],
    };
    let v2 = encode(spec, &actors, &[255]);
    let v1 = as_version_1(&v2);
    let (p2, p1) = (Policy::parse(&v2).unwrap(), Policy::parse(&v1).unwrap());
    // `for_scenario` of a dense body is `check_scenario` (and the policy as it is).
    let check = |p: &Policy, s: Scenario| {
        let checked = p.check_scenario(&scenario_shape(&s));
        let bound = p.for_scenario(&scenario_shape(&s));
        assert_eq!(bound.as_ref().map(|_| ()), checked.as_ref().map(|_| ()));
        if let Ok(b) = bound {
            assert_eq!(b.header(), p.header());
        }
        checked
    };
    for p in [&p2, &p1] {
        assert_eq!(check(p, made_for), Ok(()));
        assert_eq!(
            check(p, Scenario::paper().with_counts(4, 4, 4)),
            Err(InferenceError::WrongObsLayout {
                expected: ObsLayout::LocalViewMission,
                got: ObsLayout::LocalView
            })
        );
        assert_eq!(
            check(p, made_for.with_counts(5, 4, 4)),
            Err(InferenceError::ScenarioMismatch {
                what: "UAVs",
                policy: 4,
                scenario: 5
            })
        );
    }
    // The same 3T + 3M: version 2 knows, version 1 cannot tell.
    let mismatch = |what, policy, scenario| {
        Err(InferenceError::ScenarioMismatch {
            what,
            policy,
            scenario,
        })
    };
    for (mines, targets) in [(5, 3), (3, 5), (7, 1)] {
        let s = made_for.with_counts(4, mines, targets);
        assert_eq!(
            check(&p2, s),
            mismatch("targets", 4, targets),
            "{mines} mines, {targets} targets"
        );
        assert_eq!(check(&p1, s), Ok(()), "version 1 records only the sum");
    }
    assert_eq!(
        check(&p2, made_for.with_counts(4, 5, 4)),
        mismatch("mines", 4, 5)
    );
    assert_eq!(
        check(&p1, made_for.with_counts(4, 5, 4)),
        Err(InferenceError::WrongObsLength {
            expected: obs_dim,
            got: obs_dim + 3
        })
    );
}
