//! Statements of docs/policy-format.md that an implementation written from
//! the doc alone must get right, pinned against the code: the int8 encoder's
//! f32 arithmetic and clamp (subnormal columns), what the parser accepts in
//! an int8 layer, the header rows' details and error fields, and the order
//! and effects of the inference refusals.

use glide_policy_runtime::format::{Header, parse_header};
use glide_policy_runtime::{
    Activation, ActorSpec, Architecture, EncodeError, FormatError, InferenceError, Isa, LayerSpec,
    Normalization, ObsLayout, Policy, PolicySpec, Precision,
};

/// The file's CRC-32, recomputed after an edit.
fn refix_crc(b: &mut [u8]) {
    let n = b.len() - 4;
    let crc = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC).checksum(&b[..n]);
    b[n..].copy_from_slice(&crc.to_le_bytes());
}

fn f32_at(b: &[u8], at: usize) -> f32 {
    f32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}

/// A layer's weights and biases.
type Layer = (Vec<f32>, Vec<f32>);

/// A joint C-GLIDE file for 1 UAV over the global state of 1 target (D = 10,
/// 3 actions), with the given layers and no normalization.
fn joint(layers: &[Layer], activation: Activation, precision: Precision) -> Vec<u8> {
    encode_joint(layers, activation, precision, None).unwrap()
}

/// [`joint`]'s file, normalized with mean 0 and `inv_std` where given, or the
/// encoder's refusal.
fn encode_joint(
    layers: &[Layer],
    activation: Activation,
    precision: Precision,
    inv_std: Option<&[f32]>,
) -> Result<Vec<u8>, EncodeError> {
    let hidden: Vec<usize> = layers[..layers.len() - 1]
        .iter()
        .map(|(_, b)| b.len())
        .collect();
    let specs: Vec<LayerSpec> = layers
        .iter()
        .map(|(w, b)| LayerSpec { weight: w, bias: b })
        .collect();
    let actors = [ActorSpec {
        uav: 255,
        layers: &specs,
    }];
    let mean = [0.0f32; 10];
    let spec = PolicySpec {
        input: glide_policy_runtime::ActorInput::Observation,
        architecture: Architecture::Joint,
        activation,
        obs_layout: ObsLayout::Global,
        obs_dim: 10,
        num_uavs: 1,
        num_targets: 1,
        num_mines: 0,
        hidden: &hidden,
        action_scale: 1.0,
        normalization: inv_std.map(|inv_std| Normalization {
            mean: &mean,
            inv_std,
            clip: 0.0,
        }),
        actors: &actors,
        precision,
    };
    let mut out = vec![0u8; spec.encoded_len().unwrap()];
    let n = spec.encode(&mut out)?;
    assert_eq!(n, out.len());
    Ok(out)
}

/// The int8 encoding as docs/policy-format.md states it, written from the
/// doc: per column `m = max |w|`, `s = m / 127` in f32; per weight, where
/// `s > 0`, `clamp(roundf(w / s), -127, 127)` (f32 quotient); else 0.
fn doc_quantize(w: &[f32], d_out: usize) -> (Vec<i8>, Vec<f32>) {
    let d_in = w.len() / d_out;
    let s: Vec<f32> = (0..d_out)
        .map(|j| {
            let m = (0..d_in)
                .map(|i| w[i * d_out + j].abs())
                .fold(0.0f32, f32::max);
            m / 127.0
        })
        .collect();
    let q = w
        .iter()
        .enumerate()
        .map(|(k, &v)| {
            let sj = s[k % d_out];
            if sj > 0.0 {
                libm::roundf(v / sj).clamp(-127.0, 127.0) as i8
            } else {
                0
            }
        })
        .collect();
    (q, s)
}

/// An int8 layer as stored in the file: q (row-major), scales, biases.
struct Stored {
    q: Vec<i8>,
    s: Vec<f32>,
    b: Vec<f32>,
}

/// The int8 layers of actor 0, read from the bytes by the layout table.
fn stored_layers(bytes: &[u8], h: &Header) -> Vec<Stored> {
    let mut at = h.body_offset + 4 * h.normalization_values();
    (0..=h.num_hidden)
        .map(|l| {
            let (d_in, d_out) = (h.layer_in(l), h.layer_out(l));
            let padded = (d_in * d_out).next_multiple_of(4);
            let q = bytes[at..at + d_in * d_out]
                .iter()
                .map(|&b| b as i8)
                .collect();
            let s = (0..d_out)
                .map(|j| f32_at(bytes, at + padded + 4 * j))
                .collect();
            let b = (0..d_out)
                .map(|j| f32_at(bytes, at + padded + 4 * d_out + 4 * j))
                .collect();
            at += padded + 8 * d_out;
            Stored { q, s, b }
        })
        .collect()
}

/// The int8 pass as the doc states it, over the stored values: each output
/// sums `x[i] * q[i][j]` from +0 in input order, then is `b + s * sum`;
/// ReLU `x <= 0 ? 0 : x` between layers.
fn doc_int8_forward(layers: &[Stored], x: &[f32]) -> Vec<f32> {
    let mut v = x.to_vec();
    for (l, layer) in layers.iter().enumerate() {
        let d_out = layer.b.len();
        let mut y = vec![0.0f32; d_out];
        for (i, xi) in v.iter().enumerate() {
            for (yj, &q) in y.iter_mut().zip(&layer.q[i * d_out..(i + 1) * d_out]) {
                *yj += xi * q as f32;
            }
        }
        for (j, yj) in y.iter_mut().enumerate() {
            *yj = layer.b[j] + layer.s[j] * *yj;
            if l + 1 < layers.len() && *yj <= 0.0 {
                *yj = 0.0;
            }
        }
        v = y;
    }
    v
}

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// `n x 2^-149`: the subnormal with bit pattern `n`.
fn sub(n: u32) -> f32 {
    f32::from_bits(n)
}

/// Columns whose largest |w| is subnormal: the stored q and s are the
/// doc's formula, clamp included, and the file parses and runs as stated.
#[test]
fn int8_subnormal_columns_are_clamped_as_the_doc_states() {
    let (d_in, d_out) = (10, 6);
    let mut w0 = vec![0.0f32; d_in * d_out];
    let mut set = |i: usize, j: usize, v: f32| w0[i * d_out + j] = v;
    // Column 0: m = 1e-42 = 714 x 2^-149, s = 6 x 2^-149, q = 119 (not 127).
    set(0, 0, 1e-42);
    set(1, 0, -5e-43);
    // Column 1: m = 190 x 2^-149, s = 2^-149: roundf gives +-190, stored +-127.
    set(0, 1, sub(190));
    set(1, 1, -sub(190));
    set(2, 1, sub(100));
    // Column 2: m = 63 x 2^-149, m / 127 rounds to 0: s = 0, every q 0.
    set(0, 2, sub(63));
    set(3, 2, -sub(10));
    // Column 3: all zero. Column 4: subnormal m above the clamp's range.
    set(0, 4, 1e-40);
    set(5, 4, -3e-41);
    // Column 5: normal.
    set(0, 5, 0.5);
    set(4, 5, -0.25);
    set(9, 5, 0.125);
    let w1: Vec<f32> = (0..d_out * 3).map(|k| (k as f32 - 8.0) * 0.0625).collect();
    let layers = [
        (w0.clone(), vec![0.0; d_out]),
        (w1.clone(), vec![0.5, -0.25, 0.0]),
    ];
    let bytes = joint(&layers, Activation::Relu, Precision::Int8);
    let policy = Policy::parse(&bytes).expect("a subnormal int8 file parses");
    let h = *policy.header();
    let stored = stored_layers(&bytes, &h);

    // The scales and q the doc's formula gives, bit for bit, in every layer.
    for (layer, (w, _)) in stored.iter().zip(&layers) {
        let (q, s) = doc_quantize(w, layer.b.len());
        assert_eq!(layer.q, q);
        assert_eq!(bits(&layer.s), bits(&s));
    }
    let q = |i: usize, j: usize| stored[0].q[i * d_out + j];
    let s = &stored[0].s;
    assert_eq!((s[0].to_bits(), q(0, 0), q(1, 0)), (6, 119, -60));
    // The formula's 190 is clamped: -190 to -127; 100 stays.
    assert_eq!(s[1].to_bits(), 1);
    assert_eq!(libm::roundf(sub(190) / s[1]), 190.0);
    assert_eq!((q(0, 1), q(1, 1), q(2, 1)), (127, -127, 100));
    assert_eq!((s[2].to_bits(), q(0, 2), q(3, 2)), (0, 0, 0));
    assert_eq!((s[3].to_bits(), q(0, 3)), (0, 0));
    assert_eq!(q(0, 4), 127);
    assert!(s[4] > 0.0 && !s[4].is_normal());
    assert_eq!(q(0, 5), 127);
    assert!(stored.iter().all(|l| !l.q.contains(&-128)));

    // It runs, as the doc's int8 pass over the stored values.
    let actor = policy.actor(0).unwrap();
    for x in [
        [1e30f32, -2e30, 3e29, 0.0, 1.0, -1e30, 5e29, 0.0, 0.0, 1e30],
        [1.0, 2.0, 3.0, -4.0, 5.0, 6.0, -7.0, 8.0, 9.0, 10.0],
    ] {
        let mut out = [0.0f32; 3];
        actor.mean(ObsLayout::Global, &x, &mut out).unwrap();
        assert_eq!(bits(&out), bits(&doc_int8_forward(&stored, &x)));
        actor.act(ObsLayout::Global, &x, &mut out).unwrap();
    }
}

/// The int8 sum starts at +0: `-0` products sum to `+0`, and a `-0` bias
/// plus `s * (+0)` is `+0`; the f32 layer, starting at its `-0` bias, stays `-0`.
#[test]
fn the_int8_sum_starts_at_plus_zero() {
    // Hidden: zero weights, bias -1: ReLU gives +0 everywhere.
    let hidden = (vec![0.0f32; 10 * 4], vec![-1.0f32; 4]);
    // Output: every weight -1 (q = -127), bias -0: each product +0 * -127 = -0.
    let output = (vec![-1.0f32; 4 * 3], vec![-0.0f32; 3]);
    let layers = [hidden, output];
    let x = [0.5f32; 10];
    let mut out = [1.0f32; 3];
    let int8 = joint(&layers, Activation::Relu, Precision::Int8);
    let policy = Policy::parse(&int8).unwrap();
    let actor = policy.actor(0).unwrap();
    assert_eq!(stored_layers(&int8, policy.header())[1].q, vec![-127; 12]);
    actor.mean(ObsLayout::Global, &x, &mut out).unwrap();
    assert_eq!(bits(&out), [0; 3], "+0, not -0");
    let mut batch = [1.0f32; 6];
    actor
        .mean_batch(ObsLayout::Global, &[0.5; 20], &mut batch)
        .unwrap();
    assert_eq!(bits(&batch), [0; 6]);

    let f32_file = joint(&layers, Activation::Relu, Precision::F32);
    let policy = Policy::parse(&f32_file).unwrap();
    policy
        .actor(0)
        .unwrap()
        .mean(ObsLayout::Global, &x, &mut out)
        .unwrap();
    assert_eq!(bits(&out), [(-0.0f32).to_bits(); 3]);
}

/// The parser takes any i8 (-128 included) and any finite scale (zero,
/// negative, -0, subnormal), and runs them as stored: `b + s * sum`.
#[test]
fn int8_files_may_hold_minus_128_and_any_finite_scale() {
    let w0: Vec<f32> = (0..10 * 4).map(|k| (k % 7) as f32 - 3.0).collect();
    let w1: Vec<f32> = (0..4 * 3).map(|k| (k % 5) as f32 - 2.0).collect();
    let layers = [(w0, vec![0.5; 4]), (w1, vec![0.25; 3])];
    let mut bytes = joint(&layers, Activation::Relu, Precision::Int8);
    let h = parse_header(&bytes).unwrap();
    let at = h.body_offset;
    let scales = at + 40; // 40 q bytes, a multiple of 4: no padding.
    bytes[at] = 0x80; // q[0][0] = -128
    bytes[at + 5] = 0x80; // q[1][1] = -128
    bytes[scales..scales + 4].copy_from_slice(&(-2.0f32).to_le_bytes());
    bytes[scales + 4..scales + 8].copy_from_slice(&0.0f32.to_le_bytes());
    bytes[scales + 8..scales + 12].copy_from_slice(&(-0.0f32).to_le_bytes());
    bytes[scales + 12..scales + 16].copy_from_slice(&f32::from_bits(3).to_le_bytes());
    refix_crc(&mut bytes);
    let policy = Policy::parse(&bytes).expect("-128 and zero, negative, subnormal scales parse");
    let stored = stored_layers(&bytes, policy.header());
    assert_eq!((stored[0].q[0], stored[0].q[5]), (-128, -128));
    let actor = policy.actor(0).unwrap();
    for x in [
        [1.0f32; 10],
        [-3.0, 2.0, 1.0, 0.0, 4.0, -1.0, 2.0, 3.0, -2.0, 1.0],
    ] {
        let mut out = [0.0f32; 3];
        actor.mean(ObsLayout::Global, &x, &mut out).unwrap();
        assert_eq!(bits(&out), bits(&doc_int8_forward(&stored, &x)));
    }
    // A non-finite scale is still refused (row 22), with its offset.
    bytes[scales + 4..scales + 8].copy_from_slice(&f32::INFINITY.to_le_bytes());
    refix_crc(&mut bytes);
    assert_eq!(
        Policy::parse(&bytes).unwrap_err(),
        FormatError::NonFiniteWeight { offset: scales + 4 }
    );
}

/// What the encoder checks of the values: int8 weights only, `offset` where
/// the layer's weights start; f32 weights, biases and normalization are
/// written as given and `Policy::parse` refuses them.
#[test]
fn the_encoder_checks_only_int8_weights() {
    let good = || {
        [
            (vec![0.125f32; 10 * 4], vec![0.0; 4]),
            (vec![0.25f32; 4 * 3], vec![0.0; 3]),
        ]
    };
    let encode = |layers: &[Layer], precision, inv_std: Option<&[f32]>| {
        encode_joint(layers, Activation::Tanh, precision, inv_std)
    };
    // Header 27 bytes, body offset 28; layer 0 (int8) 40 + 16 + 16 bytes.
    let mut nan_output_weight = good();
    nan_output_weight[1].0[5] = f32::NAN;
    assert_eq!(
        encode(&nan_output_weight, Precision::Int8, None).unwrap_err(),
        EncodeError::Invalid(FormatError::NonFiniteWeight { offset: 28 + 72 })
    );
    // f32: written, then refused by the parser at the weight's own offset.
    let bytes = encode(&nan_output_weight, Precision::F32, None).unwrap();
    let weight = 28 + 4 * (10 * 4 + 4) + 4 * 5;
    assert_eq!(
        Policy::parse(&bytes).unwrap_err(),
        FormatError::NonFiniteWeight { offset: weight }
    );
    let mut inf_bias = good();
    inf_bias[0].1[2] = f32::INFINITY;
    let bytes = encode(&inf_bias, Precision::Int8, None).unwrap();
    assert_eq!(
        Policy::parse(&bytes).unwrap_err(),
        FormatError::NonFiniteWeight {
            offset: 28 + 40 + 16 + 8
        }
    );
    let bytes = encode(&good(), Precision::Int8, Some(&[0.0; 10])).unwrap();
    assert_eq!(
        Policy::parse(&bytes).unwrap_err(),
        FormatError::BadField {
            field: "normalization inverse std"
        }
    );
}

fn spec_header<'a>(
    architecture: Architecture,
    obs_layout: ObsLayout,
    obs_dim: usize,
    num_uavs: usize,
    hidden: &'a [usize],
    actors: &'a [ActorSpec<'a>],
) -> PolicySpec<'a> {
    PolicySpec {
        input: glide_policy_runtime::ActorInput::Observation,
        architecture,
        activation: Activation::Relu,
        obs_layout,
        obs_dim,
        num_uavs,
        num_targets: obs_layout.entity_count(obs_dim, num_uavs).unwrap_or(1),
        num_mines: 0,
        hidden,
        action_scale: 1.0,
        normalization: None,
        actors,
        precision: Precision::F32,
    }
}

/// Rows 12, 14 and 19 as the doc states them, and the header errors' fields.
#[test]
fn header_rows_and_error_fields() {
    let one = [ActorSpec {
        uav: 255,
        layers: &[],
    }];
    let header = |arch, layout, d, n, hidden: &[usize], actors: &[ActorSpec]| {
        spec_header(arch, layout, d, n, hidden, actors).encoded_len()
    };
    let too_wide = |layer, width| {
        Err(EncodeError::Invalid(FormatError::LayerTooWide {
            layer,
            width,
            max: 512,
        }))
    };
    let (joint, global) = (Architecture::Joint, ObsLayout::Global);
    // Row 12: every hidden width, not only the first.
    assert_eq!(
        header(joint, global, 10, 1, &[4, 8, 0], &one),
        Err(EncodeError::Invalid(FormatError::BadField {
            field: "hidden width"
        }))
    );
    // Row 19: layer 0 the input (plus N for shared), l the hidden layer l.
    assert_eq!(header(joint, global, 520, 1, &[4], &one), too_wide(0, 520));
    assert_eq!(
        header(
            Architecture::Shared,
            ObsLayout::LocalView,
            512,
            1,
            &[4],
            &one
        ),
        too_wide(0, 513)
    );
    assert_eq!(header(joint, global, 10, 1, &[513], &one), too_wide(1, 513));
    assert_eq!(
        header(joint, global, 10, 1, &[8, 600, 700], &one),
        too_wide(2, 600)
    );

    // Body offset: 24 + 2H + A (the actor indices, then T and M) rounded up to a multiple of 4.
    let layer = |d_in: usize, d_out: usize| (vec![0.5f32; d_in * d_out], vec![0.0f32; d_out]);
    for (hidden, num_actors) in [(&[4][..], 1usize), (&[4, 4], 3), (&[4, 4, 4, 4], 2)] {
        let mut dims = vec![3 + 7 * 3];
        dims.extend_from_slice(hidden);
        dims.push(3);
        let layers: Vec<Layer> = dims.windows(2).map(|d| layer(d[0], d[1])).collect();
        let specs: Vec<LayerSpec> = layers
            .iter()
            .map(|(w, b)| LayerSpec { weight: w, bias: b })
            .collect();
        let actors: Vec<ActorSpec> = (0..num_actors as u8)
            .map(|uav| ActorSpec {
                uav,
                layers: &specs,
            })
            .collect();
        let spec = spec_header(
            Architecture::PerUav,
            ObsLayout::Global,
            3 + 7 * 3,
            3,
            hidden,
            &actors,
        );
        let mut bytes = vec![0u8; spec.encoded_len().unwrap()];
        spec.encode(&mut bytes).unwrap();
        let end = 24 + 2 * hidden.len() + num_actors;
        let body = end.next_multiple_of(4);
        assert_eq!(parse_header(&bytes).unwrap().body_offset, body);
        assert_eq!(Policy::parse(&bytes).unwrap().header().body_offset, body);
        if body > end {
            assert_eq!(
                Policy::parse(&bytes[..end]).unwrap_err(),
                FormatError::Truncated {
                    needed: body,
                    got: end
                }
            );
        }
    }

    // The fields of the header errors.
    let bytes = joint_file();
    let len = bytes.len();
    let with = |at: usize, v: u8| {
        let mut b = bytes.clone();
        b[at] = v;
        Policy::parse(&b).unwrap_err()
    };
    assert_eq!(
        Policy::parse(&bytes[..3]).unwrap_err(),
        FormatError::Truncated { needed: 4, got: 3 }
    );
    assert_eq!(with(4, 4), FormatError::UnsupportedVersion { found: 4 });
    assert_eq!(with(6, 9), FormatError::BadArchitecture { found: 9 });
    assert_eq!(with(7, 0), FormatError::BadActivation { found: 0 });
    assert_eq!(with(9, 1), FormatError::BadObsLayout { found: 257 });
    assert_eq!(
        with(13, 33),
        FormatError::TooMany {
            field: "actors",
            count: 33,
            max: 32
        }
    );
    assert_eq!(
        with(14, 5),
        FormatError::TooMany {
            field: "hidden layers",
            count: 5,
            max: 4
        }
    );
    assert_eq!(
        Policy::parse(&bytes[..len - 1]).unwrap_err(),
        FormatError::Truncated {
            needed: len,
            got: len - 1
        }
    );
    let mut longer = bytes.clone();
    longer.push(0);
    assert_eq!(
        Policy::parse(&longer).unwrap_err(),
        FormatError::SizeMismatch {
            declared: len,
            got: len + 1
        }
    );
    let mut flipped = bytes.clone();
    flipped[30] ^= 1;
    let stored = u32::from_le_bytes(bytes[len - 4..].try_into().unwrap());
    let computed = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC).checksum(&flipped[..len - 4]);
    assert_eq!(
        Policy::parse(&flipped).unwrap_err(),
        FormatError::Checksum { stored, computed }
    );
}

/// A small valid f32 joint file: D = 10 -> 4 -> 3, ReLU.
fn joint_file() -> Vec<u8> {
    let w0: Vec<f32> = (0..40).map(|k| (k as f32 - 20.0) * 0.05).collect();
    let w1: Vec<f32> = (0..12).map(|k| (k as f32 - 6.0) * 0.1).collect();
    joint(
        &[(w0, vec![0.1; 4]), (w1, vec![0.0; 3])],
        Activation::Relu,
        Precision::F32,
    )
}

/// The refusals' order, their fields, and that a refused call leaves the
/// output untouched (only `NonFiniteOutput` writes it, all +0).
#[test]
fn inference_refusals_come_in_order_and_leave_the_output_untouched() {
    let bytes = joint_file();
    let policy = Policy::parse(&bytes).unwrap();
    let actor = policy.actor(0).unwrap();
    let (g, l) = (ObsLayout::Global, ObsLayout::LocalView);
    let mut nan = [0.0f32; 10];
    nan[4] = f32::NAN;
    nan[7] = f32::INFINITY;
    let short_nan = &nan[..9];
    const SENTINEL: f32 = 7.0;
    type Call<'a> = &'a dyn Fn(ObsLayout, &[f32], &mut [f32]) -> Result<(), InferenceError>;
    let mean = |a: ObsLayout, o: &[f32], out: &mut [f32]| actor.mean(a, o, out);
    let act = |a: ObsLayout, o: &[f32], out: &mut [f32]| actor.act(a, o, out);
    let mean_batch = |a: ObsLayout, o: &[f32], out: &mut [f32]| actor.mean_batch(a, o, out);
    let act_batch = |a: ObsLayout, o: &[f32], out: &mut [f32]| actor.act_batch(a, o, out);
    let singles: [Call; 2] = [&mean, &act];
    let all: [(Call, bool); 4] = [
        (&mean, false),
        (&act, false),
        (&mean_batch, true),
        (&act_batch, true),
    ];
    let check = |call: Call, layout, obs: &[f32], out_len: usize, want: InferenceError| {
        let mut out = vec![SENTINEL; out_len];
        assert_eq!(call(layout, obs, &mut out), Err(want));
        assert!(
            out.iter().all(|&v| v == SENTINEL),
            "{want:?} wrote the output"
        );
    };
    for (call, batch) in all {
        // Everything wrong: the layout comes first.
        check(
            call,
            l,
            short_nan,
            2,
            InferenceError::WrongObsLayout {
                expected: g,
                got: l,
            },
        );
        // Then the observation length, the output length, the values.
        check(
            call,
            g,
            &[f32::NAN; 25],
            2,
            InferenceError::WrongObsLength {
                expected: if batch { 20 } else { 10 },
                got: 25,
            },
        );
        check(
            call,
            g,
            &nan,
            2,
            InferenceError::WrongOutputLength {
                expected: 3,
                got: 2,
            },
        );
        check(
            call,
            g,
            &nan,
            3,
            InferenceError::NonFiniteObservation { index: 4 },
        );
    }
    for call in singles {
        check(
            call,
            g,
            short_nan,
            3,
            InferenceError::WrongObsLength {
                expected: 10,
                got: 9,
            },
        );
    }
    // Batches: the expected length is the largest multiple not above; the
    // index is into the whole slice; an empty batch is Ok and writes nothing.
    let mut two = [0.5f32; 20];
    two[13] = f32::NEG_INFINITY;
    for call in [&mean_batch as Call, &act_batch] {
        check(
            call,
            g,
            &[0.5; 29],
            6,
            InferenceError::WrongObsLength {
                expected: 20,
                got: 29,
            },
        );
        check(
            call,
            g,
            &two,
            3,
            InferenceError::WrongOutputLength {
                expected: 6,
                got: 3,
            },
        );
        check(
            call,
            g,
            &two,
            6,
            InferenceError::NonFiniteObservation { index: 13 },
        );
        assert_eq!(call(g, &[], &mut []), Ok(()));
    }
    // An instruction set this build lacks is refused before everything else.
    if let Some(isa) = Isa::ALL.into_iter().find(|i| !i.available()) {
        let mut out = [SENTINEL; 2];
        assert_eq!(
            actor.mean_on(isa, l, short_nan, &mut out),
            Err(InferenceError::UnavailableIsa { isa })
        );
        assert_eq!(
            actor.mean_batch_on(isa, l, short_nan, &mut out),
            Err(InferenceError::UnavailableIsa { isa })
        );
        assert_eq!(out, [SENTINEL; 2]);
    }
    assert_eq!(
        policy.actor_for_uav(1).unwrap_err(),
        InferenceError::NoActorForUav { uav: 1 }
    );
}

/// A mean of +inf or -inf is refused, not clipped to +-1; the output is zeroed (+0).
#[test]
fn act_refuses_an_infinite_mean_rather_than_clipping_it() {
    for sign in [1.0f32, -1.0] {
        // 1 * MAX + 1 * MAX overflows the hidden unit to +inf; the output
        // layer carries it with the sign of its weights.
        let layers = [
            (vec![f32::MAX; 10], vec![0.0]),
            (vec![sign; 3], vec![0.0; 3]),
        ];
        let bytes = joint(&layers, Activation::Relu, Precision::F32);
        let policy = Policy::parse(&bytes).unwrap();
        let actor = policy.actor(0).unwrap();
        let x = [1.0f32; 10];
        let mut out = [0.5f32; 3];
        assert_eq!(
            actor.act(ObsLayout::Global, &x, &mut out),
            Err(InferenceError::NonFiniteOutput { index: 0 })
        );
        assert_eq!(bits(&out), [0; 3]);
        let mut batch = [0.5f32; 6];
        assert_eq!(
            actor.act_batch(ObsLayout::Global, &[1.0; 20], &mut batch),
            Err(InferenceError::NonFiniteOutput { index: 0 })
        );
        assert_eq!(bits(&batch), [0; 6]);
    }
}

/// The doc's claims on the int8 scale of a column whose largest |w| is `m`,
/// over every positive finite f32: `s = m / 127` is 0 exactly for
/// `m <= 63 x 2^-149`; `roundf(m / s)` exceeds 127 (up to 190) only for `m`
/// from `128 x 2^-149` to `16065 x 2^-149`, and is exactly 127 for every
/// larger `m`. Every `m < 2^-118` is tried; above it `m / 127` and `m / s`
/// are normal, so scaling `m` by a power of 2 scales `s` exactly and leaves
/// `m / s` unchanged: the binade [1, 2) stands for every exponent up to `f32::MAX`.
#[test]
fn the_clamp_acts_only_on_subnormal_columns() {
    let (mut clamped_min, mut clamped_max, mut q_max) = (u32::MAX, 0, 0.0f32);
    let mut below_127 = false;
    for bits in (1u32..0x0480_0000).chain(0x3f80_0000..0x4000_0000) {
        let m = f32::from_bits(bits);
        let s = m / 127.0;
        if s == 0.0 {
            assert!(bits <= 63, "{m:e}");
            continue;
        }
        assert!(bits > 63);
        let q = libm::roundf(m / s);
        q_max = q_max.max(q);
        if q > 127.0 {
            clamped_min = clamped_min.min(bits);
            clamped_max = clamped_max.max(bits);
        } else if q < 127.0 {
            below_127 = true;
            assert!(bits <= 16065, "{m:e}");
        }
    }
    assert_eq!((clamped_min, clamped_max, q_max), (128, 16065, 190.0));
    assert!(below_127);
    let m = 1e-42f32;
    assert_eq!(
        ((m / 127.0).to_bits(), libm::roundf(m / (m / 127.0))),
        (6, 119.0)
    );
}
