//! An actor of an f32 policy file as an ONNX model (`glide export --format
//! onnx`): the computation the runtime runs, in ONNX's operators, for the
//! tools a team already has (ONNX Runtime, Netron, TensorRT).
//!
//! The graph, opset 13, batch dimension `batch`:
//! `obs [batch, obs_dim]` -> (with normalization: `Sub` the mean, `Mul` the
//! inverse std, `Clip` to the clip) -> per layer `Gemm` (`x W + b`, `W` as
//! the file stores it, `d_in x d_out`) and the activation (`Relu` or `Tanh`)
//! between layers -> `mean [batch, action_dim]`, and `Clip` to [-1, 1] ->
//! `action`. A shared D-GLIDE actor's one-hot id selects one row of its
//! first layer's weights: the model adds that row after the first `Gemm`
//! (`x W + b + W[obs_dim + id, :]`, the same exact value as the runtime's
//! pass over the one-hot input), so its input is the observation alone, as
//! for the other actors.
//!
//! ONNX Runtime sums each product in its own order, with fused multiply-adds
//! where the CPU has them; the runtime in its fixed order without. Both are
//! within the same bound of the exact value (`docs/onnx.md`), which the test
//! computes per observation and asserts.
//!
//! The protobuf is written by hand (`protobuf.rs`): seven message types, a
//! few fields each, rather than a code generator and the `onnx.proto` schema.

pub mod import;

use std::path::{Path, PathBuf};

use glide_policy_runtime::{Activation, Actor, Architecture, Policy, Precision};

use crate::checkpoint::write_atomic;
use crate::error::{Result, TrainError};
use crate::protobuf::{bytes, string, varint_field};

/// Writes every actor of the f32 policy file `path` as ONNX beside it:
/// `<stem>.onnx` for the joint (C-GLIDE) actor, `<stem>-uav<i>.onnx` for each
/// UAV's (D-GLIDE; the shared actor once per UAV, with its id), `<stem>.onnx`
/// for a file of one UAV's actor.
pub fn export_policy_file(path: &Path) -> Result<Vec<PathBuf>> {
    let bytes = glide_eval::read_policy_file(path).map_err(|e| TrainError::io(path, e))?;
    let policy = Policy::parse(&bytes)?;
    let stem = path.with_extension("");
    let stem = stem.to_string_lossy();
    let mut written = Vec::new();
    let h = *policy.header();
    let named = |suffix: String| PathBuf::from(format!("{stem}{suffix}.onnx"));
    let models: Vec<(PathBuf, Actor<'_>)> = match policy.architecture() {
        Architecture::Joint => vec![(named(String::new()), policy.actor_for_uav(0)?)],
        // One actor run by every UAV with its id: a model per UAV.
        Architecture::Shared => (0..h.num_uavs)
            .map(|i| Ok((named(format!("-uav{i}")), policy.actor_for_uav(i)?)))
            .collect::<Result<_>>()?,
        // The file's actors, each named by its UAV (a file of one UAV's
        // actor, `policy-uav2.glpf`, gives `policy-uav2.onnx`).
        Architecture::PerUav => (0..h.num_actors)
            .map(|k| {
                let uav = usize::from(h.actor_uav[k]);
                let suffix = if h.num_actors == 1 {
                    String::new()
                } else {
                    format!("-uav{uav}")
                };
                Ok((named(suffix), policy.actor_for_uav(uav)?))
            })
            .collect::<Result<_>>()?,
    };
    for (out, actor) in models {
        let name = out
            .file_stem()
            .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
        let model = actor_model(&actor, &name).map_err(|e| TrainError::Other(e.to_string()))?;
        write_atomic(&out, &model).map_err(|e| TrainError::io(&out, e))?;
        written.push(out);
    }
    Ok(written)
}

/// Why an actor cannot be written as ONNX.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) enum OnnxError {
    /// The file stores int8 weights, which the pass computes otherwise.
    NotF32(Precision),
    /// The actor's input has features of an input stage (named) that this
    /// exporter does not write as ONNX operators.
    InputStage(&'static str),
}

impl std::fmt::Display for OnnxError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::NotF32(p) => write!(
                f,
                "ONNX export reads f32 policy files; this one stores {p:?} weights (export the run's f32 policy.glpf)"
            ),
            Self::InputStage(name) => write!(
                f,
                "ONNX export writes actors whose input is the observation; this one's input stage is `{name}` (docs/onnx.md)"
            ),
        }
    }
}

impl std::error::Error for OnnxError {}

/// The ONNX model of `actor`, named `name` (its graph's name).
pub(crate) fn actor_model(actor: &Actor<'_>, name: &str) -> Result<Vec<u8>, OnnxError> {
    let h = *actor.header();
    if h.precision != Precision::F32 {
        return Err(OnnxError::NotF32(h.precision));
    }
    if h.input != glide_policy_runtime::ActorInput::Observation {
        return Err(OnnxError::InputStage(h.input.name()));
    }
    let d = h.obs_dim;
    let mut g = Graph::default();
    let mut x = "obs".to_string();
    if actor.normalization(0).is_some() {
        let (mut mean, mut inv_std, mut clip) = (Vec::new(), Vec::new(), 0.0);
        for i in 0..d {
            let (m, s, c) = actor.normalization(i).expect("normalized, i < obs_dim");
            mean.push(m);
            inv_std.push(s);
            clip = c;
        }
        g.initializer("norm_mean", &[1, d as i64], &mean);
        g.initializer("norm_inv_std", &[1, d as i64], &inv_std);
        g.node("Sub", &[&x, "norm_mean"], "centred");
        g.node("Mul", &["centred", "norm_inv_std"], "scaled");
        x = "scaled".into();
        if clip > 0.0 {
            g.initializer("norm_clip_lo", &[], &[-clip]);
            g.initializer("norm_clip_hi", &[], &[clip]);
            g.node("Clip", &[&x, "norm_clip_lo", "norm_clip_hi"], "normalized");
            x = "normalized".into();
        }
    }
    for l in 0..=h.num_hidden {
        let (w, b) = actor.layer_f32(l).expect("an f32 layer l <= num_hidden");
        let (d_in, d_out) = (h.layer_in(l), h.layer_out(l));
        let bias: Vec<f32> = (0..d_out).map(|j| b.get(j)).collect();
        // The shared actor's one-hot id selects one row of the first layer,
        // added after the observation's products (not folded into the bias,
        // which would round once more, to another exact value).
        let agent_row: Option<Vec<f32>> = match (l, actor.agent()) {
            (0, Some(agent)) => Some((0..d_out).map(|j| w.get((d + agent) * d_out + j)).collect()),
            _ => None,
        };
        let rows = if agent_row.is_some() { d } else { d_in };
        let weights: Vec<f32> = (0..rows * d_out).map(|k| w.get(k)).collect();
        let (wn, bn) = (format!("w{l}"), format!("b{l}"));
        g.initializer(&wn, &[rows as i64, d_out as i64], &weights);
        g.initializer(&bn, &[d_out as i64], &bias);
        let last = l == h.num_hidden;
        let y = if last {
            "mean".to_string()
        } else {
            format!("z{l}")
        };
        match agent_row {
            Some(row) => {
                g.initializer("agent_row", &[d_out as i64], &row);
                g.node("Gemm", &[&x, &wn, &bn], "z0_obs");
                g.node("Add", &["z0_obs", "agent_row"], &y);
            }
            None => g.node("Gemm", &[&x, &wn, &bn], &y),
        }
        x = y;
        if !last {
            let a = format!("h{l}");
            let op = match h.activation {
                Activation::Relu => "Relu",
                Activation::Tanh => "Tanh",
            };
            g.node(op, &[&x], &a);
            x = a;
        }
    }
    g.initializer("action_lo", &[], &[-1.0]);
    g.initializer("action_hi", &[], &[1.0]);
    g.node("Clip", &["mean", "action_lo", "action_hi"], "action");
    Ok(g.model(name, d, h.action_dim))
}

/// A graph being written: its nodes and initializers, encoded as they come.
#[derive(Default)]
struct Graph {
    nodes: Vec<u8>,
    initializers: Vec<u8>,
    count: usize,
}

impl Graph {
    fn node(&mut self, op: &str, inputs: &[&str], output: &str) {
        let mut n = Vec::new();
        for i in inputs {
            string(&mut n, 1, i);
        }
        string(&mut n, 2, output);
        string(&mut n, 3, &format!("{op}_{}", self.count));
        string(&mut n, 4, op);
        self.count += 1;
        bytes(&mut self.nodes, 1, &n);
    }

    /// A float tensor of `dims` (row-major) holding `values`.
    fn initializer(&mut self, name: &str, dims: &[i64], values: &[f32]) {
        let mut t = Vec::new();
        for &d in dims {
            varint_field(&mut t, 1, d as u64);
        }
        varint_field(&mut t, 2, FLOAT);
        string(&mut t, 8, name);
        let raw: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        bytes(&mut t, 9, &raw);
        bytes(&mut self.initializers, 5, &t);
    }

    fn model(self, name: &str, obs_dim: usize, action_dim: usize) -> Vec<u8> {
        let mut graph = self.nodes;
        string(&mut graph, 2, name);
        graph.extend_from_slice(&self.initializers);
        bytes(&mut graph, 11, &value_info("obs", obs_dim));
        bytes(&mut graph, 12, &value_info("mean", action_dim));
        bytes(&mut graph, 12, &value_info("action", action_dim));
        let mut model = Vec::new();
        varint_field(&mut model, 1, IR_VERSION);
        string(&mut model, 2, "glide");
        string(&mut model, 3, env!("CARGO_PKG_VERSION"));
        bytes(&mut model, 7, &graph);
        let mut opset = Vec::new();
        string(&mut opset, 1, "");
        varint_field(&mut opset, 2, OPSET);
        bytes(&mut model, 8, &opset);
        model
    }
}

/// `TensorProto.DataType.FLOAT`.
const FLOAT: u64 = 1;
/// The IR version of opset 13's ONNX release (1.8).
const IR_VERSION: u64 = 7;
/// The operator set: `Clip` takes its bounds as inputs from 11 on.
const OPSET: u64 = 13;

/// A float tensor input or output of shape `[batch, width]`.
fn value_info(name: &str, width: usize) -> Vec<u8> {
    let mut batch = Vec::new();
    string(&mut batch, 2, "batch");
    let mut cols = Vec::new();
    varint_field(&mut cols, 1, width as u64);
    let mut shape = Vec::new();
    bytes(&mut shape, 1, &batch);
    bytes(&mut shape, 1, &cols);
    let mut tensor = Vec::new();
    varint_field(&mut tensor, 1, FLOAT);
    bytes(&mut tensor, 2, &shape);
    let mut ty = Vec::new();
    bytes(&mut ty, 1, &tensor);
    let mut v = Vec::new();
    string(&mut v, 1, name);
    bytes(&mut v, 2, &ty);
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A normalized Tanh actor of the shared architecture: the graph says
    /// what the runtime does, in order (the numbers are checked against ONNX
    /// Runtime on the trained architectures by python/tests/test_onnx.py).
    #[test]
    fn a_normalized_tanh_actor_is_written_as_its_pass() {
        use glide_policy_runtime::format::NO_UAV;
        use glide_policy_runtime::{ActorSpec, LayerSpec, Normalization, ObsLayout, PolicySpec};
        let (d, n) = (glide_kernel::comm::local_obs_dim(2, 1, 1), 2);
        let mut w0 = vec![0.5f32; (d + n) * 4];
        // UAV 1's one-hot row, which only the folded bias can carry.
        w0[(d + 1) * 4..(d + 2) * 4].fill(0.75);
        let w1 = vec![0.25f32; 4 * 3];
        let (b0, b1) = (vec![0.0f32; 4], vec![0.0f32; 3]);
        let layers = [
            LayerSpec {
                weight: &w0,
                bias: &b0,
            },
            LayerSpec {
                weight: &w1,
                bias: &b1,
            },
        ];
        let actors = [ActorSpec {
            uav: NO_UAV,
            layers: &layers,
        }];
        let (mean, inv) = (vec![0.1f32; d], vec![2.0f32; d]);
        let spec = PolicySpec {
            input: glide_policy_runtime::ActorInput::Observation,
            precision: Precision::F32,
            architecture: Architecture::Shared,
            activation: Activation::Tanh,
            obs_layout: ObsLayout::LocalView,
            obs_dim: d,
            num_uavs: n,
            num_targets: 1,
            num_mines: 1,
            hidden: &[4],
            action_scale: 50.0,
            normalization: Some(Normalization {
                mean: &mean,
                inv_std: &inv,
                clip: 5.0,
            }),
            actors: &actors,
        };
        let mut bytes = vec![0u8; spec.encoded_len().unwrap()];
        let len = spec.encode(&mut bytes).unwrap();
        let policy = Policy::parse(&bytes[..len]).unwrap();
        let model = actor_model(&policy.actor_for_uav(1).unwrap(), "t").unwrap();
        let text = String::from_utf8_lossy(&model);
        let order = [
            "Sub_", "Mul_", "Clip_", "Gemm_", "Add_", "Tanh_", "Gemm_", "Clip_",
        ];
        let mut at = 0;
        for op in order {
            at += text[at..]
                .find(op)
                .unwrap_or_else(|| panic!("{op} after byte {at}"))
                + 1;
        }
        // UAV 1's row, 0.75 for each output, added as its own tensor; the
        // model's weights are the observation's rows alone.
        let b0 = 0.75f32.to_le_bytes();
        assert_eq!(
            model
                .windows(16)
                .filter(|w| *w == [b0, b0, b0, b0].concat())
                .count(),
            1
        );
    }

    /// An actor with the egocentric input stage is refused by name, not
    /// written without its features.
    #[test]
    fn an_egocentric_actor_is_refused() {
        use crate::model::{Mlp, Model};
        use crate::nets::{InputChoice, NetLayout};
        let s = glide_kernel::Scenario::paper_mission();
        let model = Mlp::new(NetLayout::with_input(
            &s,
            Architecture::PerUav,
            InputChoice::Egocentric,
            &[8],
        ));
        let bytes = model
            .export(&model.init(1, -1.0), 50.0, None, Precision::F32)
            .unwrap();
        let policy = Policy::parse(&bytes).unwrap();
        let err = actor_model(&policy.actor_for_uav(0).unwrap(), "t").unwrap_err();
        assert_eq!(err, OnnxError::InputStage("egocentric"));
        assert!(err.to_string().contains("`egocentric`"), "{err}");
    }
}
