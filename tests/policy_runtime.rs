//! The policy runtime: file round trips, one error per defect, no panic on any
//! bytes, and inference that matches a plain reference implementation bit for bit.

mod common;
use common::{Weights, encode, random_weights, splitmix};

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
        architecture,
        activation,
        obs_layout: ObsLayout::Global,
        obs_dim,
        num_uavs: uavs,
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
        20,
        3,
        &[32],
        &[255],
        true,
    );
    let policy = Policy::parse(&b.bytes).unwrap();
    let x = obs(20, 9);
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
        let b = build(a, Activation::Relu, 20, 3, &[8], &uavs, false);
        let policy = Policy::parse(&b.bytes).unwrap();
        assert_eq!(policy.num_actors(), a.actor_count(3), "{a}");
        let actor = policy.actor_for_uav(0).unwrap();
        assert_eq!(actor.action_dim(), a.action_dim(3), "{a}");
        assert_eq!(policy.header().input_dim(), a.input_dim(20, 3), "{a}");
    }
    assert_eq!(Architecture::from_name("dglide-separate"), None);
}

#[test]
fn per_uav_files_carry_only_their_actors() {
    let b = build(
        Architecture::PerUav,
        Activation::Relu,
        30,
        4,
        &[16, 16],
        &[2, 0],
        false,
    );
    let policy = Policy::parse(&b.bytes).unwrap();
    assert_eq!(policy.num_actors(), 2);
    let x = obs(30, 1);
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
        40,
        2,
        &[64, 48],
        &[255],
        true,
    );
    let policy = Policy::parse(&b.bytes).unwrap();
    let actor = policy.actor(0).unwrap();
    for batch in [0usize, 1, 3, 4, 6, 9, 64] {
        let xs = obs(40 * batch, batch as u64);
        let mut out = vec![0.0f32; 6 * batch];
        actor.act_batch(ObsLayout::Global, &xs, &mut out).unwrap();
        for (x, o) in xs.chunks_exact(40).zip(out.chunks_exact(6)) {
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

fn refix_crc(bytes: &mut [u8]) {
    let n = bytes.len();
    let crc = crc32(&bytes[..n - 4]);
    bytes[n - 4..].copy_from_slice(&crc.to_le_bytes());
}

/// zlib's CRC-32, bit by bit: independent of the runtime's table.
fn crc32(data: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &b in data {
        crc ^= b as u32;
        for _ in 0..8 {
            crc = if crc & 1 != 0 {
                (crc >> 1) ^ 0xedb8_8320
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

#[test]
fn one_error_per_defect() {
    let b = build(
        Architecture::Joint,
        Activation::Relu,
        10,
        1,
        &[8],
        &[255],
        false,
    );
    let good = b.bytes.clone();
    let header: Header = parse_header(&good).unwrap();
    let with = |f: &dyn Fn(&mut Vec<u8>)| {
        let mut v = good.clone();
        f(&mut v);
        Policy::parse(&v).map(|_| ()).unwrap_err()
    };
    assert_eq!(with(&|v| v[0] = b'X'), FormatError::BadMagic);
    assert_eq!(
        with(&|v| v[4] = 2),
        FormatError::UnsupportedVersion { found: 2 }
    );
    assert_eq!(
        with(&|v| v[6] = 9),
        FormatError::BadArchitecture { found: 9 }
    );
    assert_eq!(with(&|v| v[7] = 0), FormatError::BadActivation { found: 0 });
    assert_eq!(with(&|v| v[8] = 7), FormatError::BadObsLayout { found: 7 });
    assert_eq!(
        with(&|v| v.truncate(10)),
        FormatError::Truncated {
            needed: 16,
            got: 10
        }
    );
    assert_eq!(
        with(&|v| v.truncate(good.len() - 8)),
        FormatError::Truncated {
            needed: good.len(),
            got: good.len() - 8
        }
    );
    assert_eq!(
        with(&|v| v.push(0)),
        FormatError::SizeMismatch {
            declared: good.len(),
            got: good.len() + 1
        }
    );
    // Hidden width 600 (> MAX_WIDTH) declared: the input of layer 1 is too wide.
    assert!(matches!(
        with(&|v| v[16..18].copy_from_slice(&600u16.to_le_bytes())),
        FormatError::LayerTooWide {
            layer: 1,
            width: 600,
            ..
        }
    ));
    assert!(matches!(
        with(&|v| v[14] = 5),
        FormatError::TooMany {
            field: "hidden layers",
            ..
        }
    ));
    let at = header.body_offset + 8;
    assert_eq!(
        with(&|v| {
            v[at..at + 4].copy_from_slice(&f32::INFINITY.to_le_bytes());
            refix_crc(v);
        }),
        FormatError::NonFiniteWeight { offset: at }
    );
    assert!(matches!(
        with(&|v| v[at] ^= 1),
        FormatError::Checksum { .. }
    ));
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
        architecture: Architecture::Joint,
        activation: Activation::Relu,
        obs_layout: ObsLayout::Global,
        obs_dim: 10,
        num_uavs: 1,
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
        12,
        2,
        &[16, 16],
        &[255],
        false,
    );
    let policy = Policy::parse(&b.bytes).unwrap();
    let actor = policy.actor(0).unwrap();
    for v in [3e38f32, f32::MAX] {
        let x = vec![v; 12];
        let mut out = vec![0.5f32; 6];
        let err = actor.act(ObsLayout::Global, &x, &mut out).unwrap_err();
        assert!(
            matches!(err, InferenceError::NonFiniteOutput { .. }),
            "{err:?}"
        );
        assert_eq!(out, vec![0.0; 6], "no half-valid action survives");
        let mut batch = vec![0.5f32; 12];
        let xs = [obs(12, 1), x].concat();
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
        x in prop::collection::vec(finite_f32(), 4 * 10),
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
        let b = build_with_gain(architecture, Activation::Relu, 10, 2, &[8, 8], &uavs, normalized, gain);
        let Ok(policy) = Policy::parse(&b.bytes) else {
            // Weights that do not fit the file (non-finite) are refused at parse.
            return Ok(());
        };
        let actor = policy.actor_for_uav(0).unwrap();
        let da = actor.action_dim();
        let mut out = vec![0.0f32; da];
        match actor.act(ObsLayout::Global, &x[..10], &mut out) {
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
        let b = build(Architecture::PerUav, Activation::Relu, 12, 3, &[8, 6], &[1, 2], true);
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

#[test]
fn every_instruction_set_gives_the_same_bits() {
    use glide::runtime::Isa;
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
        for isa in [Isa::Portable, Isa::Avx2, Isa::Avx512] {
            if !isa.available() {
                // An unavailable set falls back to the portable kernel: the
                // comparison below would then prove nothing about it.
                println!("{isa:?} is not available on this CPU: NOT compared");
                assert!(
                    std::env::var("CI").as_deref() != Ok("true"),
                    "CI must run on a CPU with {isa:?}"
                );
                continue;
            }
            println!("{isa:?}: compared");
            let mut got = vec![0.0f32; 12 * 11];
            actor
                .mean_batch_on(isa, ObsLayout::Global, &xs, &mut got)
                .unwrap();
            assert_eq!(bits(&got), bits(&want), "{isa:?} batch");
            for (x, w) in xs.chunks_exact(61).zip(want.chunks_exact(12)) {
                let mut one = [0.0f32; 12];
                actor.mean_on(isa, ObsLayout::Global, x, &mut one).unwrap();
                assert_eq!(bits(&one), bits(w), "{isa:?} single");
            }
        }
    }
}

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}
