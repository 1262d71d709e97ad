//! An MLP actor trained elsewhere, as ONNX, into a policy file (`glide
//! import`): what Stable-Baselines3's or CleanRL's policy networks export
//! (`torch.onnx.export` of `Linear` and `Tanh`/`ReLU` layers), so the
//! onboard runtime can fly it.
//!
//! The graph must be one chain from its one input: optionally a
//! normalization (`Sub` a mean, then `Mul` an inverse std or `Div` a std,
//! then a symmetric `Clip`), then dense layers (`Gemm`, or `MatMul` then
//! `Add`) with one kind of activation (`Relu` or `Tanh`) between them, the
//! last one linear, optionally followed by `Clip(-1, 1)` (what the runtime's
//! action does anyway). `Identity`, `Flatten` and a `Cast` to float32 are
//! passed over. Every
//! other operator, a branch, a non-float or external tensor, or a `Gemm`
//! attribute the format cannot hold is refused, naming it.
//!
//! What changes no value: the weights are copied as they are (`Gemm`'s
//! `transB = 1` weights, `[d_out, d_in]`, transposed, which moves values
//! only). What rounds: a `Div` by a std becomes a `Mul` by its reciprocal
//! (one f32 division each, so the normalized input can differ by an ulp),
//! and an `Add` of a constant after a dense layer that has a bias is folded
//! into it (one f32 addition per output). `docs/onnx.md`, "ONNX in".

use std::collections::BTreeMap;

use glide_kernel::Scenario;
use glide_policy_runtime::{
    Activation, ActorInput, ActorSpec, Architecture, EncodeError, LayerSpec, Normalization,
    PolicySpec, Precision, format::NO_UAV,
};

use crate::protobuf::{Malformed, Wire, fields, read_varint};

/// Why an ONNX model cannot become a policy file.
#[derive(Clone, Debug, PartialEq)]
pub enum ImportError {
    /// The bytes are not the protobuf of an ONNX model.
    Malformed(String),
    /// An operator outside the supported MLP (named, with its node's name).
    Unsupported {
        /// The operator type.
        op: String,
        /// The node's name (or its output's, where it has none).
        node: String,
    },
    /// The graph is not the supported chain (what is wrong with it).
    Graph(String),
    /// A tensor the import cannot read: not float32, stored outside the
    /// file, or of a shape its place does not allow (what, and why).
    Tensor(String),
    /// The network does not fit the scenario and architecture named.
    Shape(String),
    /// The policy file refused the network (too many layers, too wide).
    Encode(EncodeError),
}

impl std::fmt::Display for ImportError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Malformed(why) => write!(f, "not an ONNX model: {why}"),
            Self::Unsupported { op, node } => write!(
                f,
                "operator {op} (node {node}) is not one of an MLP actor: glide imports \
                 Gemm, MatMul + Add, Relu, Tanh, a Sub/Mul/Div/Clip normalization, a final \
                 Clip(-1, 1), Identity, Flatten and Cast to float32 (docs/onnx.md)"
            ),
            Self::Graph(why) => write!(f, "the ONNX graph is not a chain of MLP layers: {why}"),
            Self::Tensor(why) => write!(f, "ONNX tensor: {why}"),
            Self::Shape(why) => write!(f, "the network does not fit: {why}"),
            Self::Encode(e) => write!(f, "the policy file refuses the network: {e}"),
        }
    }
}

impl std::error::Error for ImportError {}

impl From<Malformed> for ImportError {
    fn from(m: Malformed) -> Self {
        Self::Malformed(m.0)
    }
}

/// A float tensor: its dimensions and values (row-major).
#[derive(Clone, Debug, PartialEq)]
struct Tensor {
    dims: Vec<usize>,
    values: Vec<f32>,
}

/// One node of the graph.
#[derive(Clone, Debug, Default)]
struct Node {
    op: String,
    name: String,
    inputs: Vec<String>,
    outputs: Vec<String>,
    ints: BTreeMap<String, i64>,
    floats: BTreeMap<String, f32>,
    tensor: Option<Tensor>,
}

/// The MLP an ONNX model holds, in the policy file's terms.
#[derive(Clone, Debug, PartialEq)]
pub struct ImportedMlp {
    /// Width of its input.
    pub input_dim: usize,
    /// Its hidden layers' widths.
    pub hidden: Vec<usize>,
    /// Width of its output.
    pub output_dim: usize,
    /// The hidden layers' activation.
    pub activation: Activation,
    /// Per layer: weights `[d_in, d_out]` row-major (`y = x W + b`), biases `[d_out]`.
    pub layers: Vec<(Vec<f32>, Vec<f32>)>,
    /// The input's normalization: mean, inverse std, clip (0: none).
    pub normalization: Option<(Vec<f32>, Vec<f32>, f32)>,
}

/// The MLP of the ONNX model `bytes`.
pub fn read_mlp(bytes: &[u8]) -> Result<ImportedMlp, ImportError> {
    let graph = fields(bytes)?
        .into_iter()
        .find_map(|(f, v)| match (f, v) {
            (7, Wire::Bytes(g)) => Some(g),
            _ => None,
        })
        .ok_or_else(|| ImportError::Malformed("the model has no graph".into()))?;
    let (nodes, mut constants, inputs, outputs) = read_graph(graph)?;
    // Constant nodes are tensors too.
    let mut chain_nodes = Vec::new();
    for n in nodes {
        if n.op == "Constant" {
            let t = n.tensor.clone().ok_or_else(|| {
                ImportError::Tensor(format!("Constant {} holds no float tensor", n.name))
            })?;
            for o in &n.outputs {
                constants.insert(o.clone(), t.clone());
            }
        } else {
            chain_nodes.push(n);
        }
    }
    let free: Vec<&String> = inputs
        .iter()
        .filter(|i| !constants.contains_key(*i))
        .collect();
    let [input] = free[..] else {
        return Err(ImportError::Graph(format!(
            "it has {} inputs that are not constants ({}); an actor reads one observation",
            free.len(),
            free.iter()
                .map(|s| s.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        )));
    };
    let (ops, end) = walk(&chain_nodes, &constants, input)?;
    if !outputs.contains(&end) {
        return Err(ImportError::Graph(format!(
            "the chain ends at {end}, which is not among the graph's outputs ({})",
            outputs.join(", ")
        )));
    }
    assemble(ops)
}

/// The graph's nodes, its initializers (float tensors by name), its input
/// names and its output names.
type GraphParts = (
    Vec<Node>,
    BTreeMap<String, Tensor>,
    Vec<String>,
    Vec<String>,
);

fn read_graph(graph: &[u8]) -> Result<GraphParts, ImportError> {
    let (mut nodes, mut inits, mut inputs, mut outputs) =
        (Vec::new(), BTreeMap::new(), Vec::new(), Vec::new());
    for (f, v) in fields(graph)? {
        match (f, v) {
            (1, Wire::Bytes(n)) => nodes.push(read_node(n)?),
            (5, Wire::Bytes(t)) => {
                let (name, t) = read_tensor(t)?;
                inits.insert(name, t);
            }
            (11 | 12, Wire::Bytes(v)) => {
                for (g, x) in fields(v)? {
                    if let (1, Wire::Bytes(name)) = (g, x) {
                        let list = if f == 11 { &mut inputs } else { &mut outputs };
                        list.push(text(name)?);
                    }
                }
            }
            _ => {}
        }
    }
    Ok((nodes, inits, inputs, outputs))
}

fn text(b: &[u8]) -> Result<String, ImportError> {
    String::from_utf8(b.to_vec()).map_err(|_| ImportError::Malformed("a name is not UTF-8".into()))
}

fn read_node(b: &[u8]) -> Result<Node, ImportError> {
    let mut n = Node::default();
    for (f, v) in fields(b)? {
        match (f, v) {
            (1, Wire::Bytes(s)) => n.inputs.push(text(s)?),
            (2, Wire::Bytes(s)) => n.outputs.push(text(s)?),
            (3, Wire::Bytes(s)) => n.name = text(s)?,
            (4, Wire::Bytes(s)) => n.op = text(s)?,
            (7, Wire::Bytes(s)) if !s.is_empty() && s != b"ai.onnx" => {
                return Err(ImportError::Unsupported {
                    op: format!("{}::{}", text(s)?, n.op),
                    node: n.name,
                });
            }
            (5, Wire::Bytes(a)) => read_attribute(a, &mut n)?,
            _ => {}
        }
    }
    if n.name.is_empty() {
        n.name = n.outputs.first().cloned().unwrap_or_default();
    }
    Ok(n)
}

fn read_attribute(b: &[u8], n: &mut Node) -> Result<(), ImportError> {
    let (mut name, mut int, mut float, mut tensor) = (String::new(), None, None, None);
    for (f, v) in fields(b)? {
        match (f, v) {
            (1, Wire::Bytes(s)) => name = text(s)?,
            (2, Wire::Fixed32(x)) => float = Some(f32::from_le_bytes(x)),
            (3, Wire::Varint(x)) => int = Some(x as i64),
            (5, Wire::Bytes(t)) => tensor = Some(read_tensor(t)?.1),
            _ => {}
        }
    }
    if let Some(i) = int {
        n.ints.insert(name.clone(), i);
    }
    if let Some(x) = float {
        n.floats.insert(name.clone(), x);
    }
    if name == "value" {
        n.tensor = tensor;
    }
    Ok(())
}

/// `TensorProto.DataType.FLOAT`.
const FLOAT: u64 = 1;

fn read_tensor(b: &[u8]) -> Result<(String, Tensor), ImportError> {
    let (mut name, mut dims, mut ty, mut raw, mut floats, mut external) =
        (String::new(), Vec::new(), None, None, Vec::new(), false);
    for (f, v) in fields(b)? {
        match (f, v) {
            (1, Wire::Varint(d)) => dims.push(d),
            (1, Wire::Bytes(packed)) => {
                let mut at = 0;
                while at < packed.len() {
                    dims.push(read_varint(packed, &mut at)?);
                }
            }
            (2, Wire::Varint(t)) => ty = Some(t),
            (4, Wire::Fixed32(x)) => floats.push(f32::from_le_bytes(x)),
            (4, Wire::Bytes(packed)) => floats.extend(
                packed
                    .chunks_exact(4)
                    .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])),
            ),
            (8, Wire::Bytes(s)) => name = text(s)?,
            (9, Wire::Bytes(r)) => raw = Some(r),
            (14, Wire::Varint(1)) => external = true,
            _ => {}
        }
    }
    if external {
        return Err(ImportError::Tensor(format!(
            "{name} is stored outside the model file (save the model with its weights inside)"
        )));
    }
    if ty != Some(FLOAT) {
        return Err(ImportError::Tensor(format!(
            "{name} has data type {} (float32, type 1, is read)",
            ty.map_or("none".into(), |t| t.to_string())
        )));
    }
    let values = match raw {
        Some(r) if r.len() % 4 == 0 => r
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect(),
        Some(r) => {
            return Err(ImportError::Tensor(format!(
                "{name}'s raw data is {} bytes, not whole float32s",
                r.len()
            )));
        }
        None => floats,
    };
    let dims: Vec<usize> = dims.into_iter().map(|d| d as usize).collect();
    let count = dims
        .iter()
        .try_fold(1usize, |n, &d| n.checked_mul(d))
        .ok_or_else(|| {
            ImportError::Tensor(format!(
                "{name}'s shape {dims:?} has more values than an index holds"
            ))
        })?;
    if count != values.len() {
        return Err(ImportError::Tensor(format!(
            "{name} has shape {dims:?} but {} values",
            values.len()
        )));
    }
    if let Some(at) = values.iter().position(|v| !v.is_finite()) {
        return Err(ImportError::Tensor(format!(
            "{name}'s value {at} is not finite"
        )));
    }
    Ok((name, Tensor { dims, values }))
}

/// One step of the chain, its constants read.
#[derive(Clone, Debug, PartialEq)]
enum Op {
    Sub(Vec<f32>),
    Mul(Vec<f32>),
    Div(Vec<f32>),
    Clip(f32, f32),
    /// Weights `[d_in, d_out]`, a bias (or none yet).
    Dense(Vec<f32>, usize, usize, Option<Vec<f32>>),
    /// A constant added (after a dense layer: its bias).
    Add(Vec<f32>),
    Act(Activation),
}

/// Follows the chain from `input` through every node, in order.
/// Returns the operators and the tensor the chain ends at.
fn walk(
    nodes: &[Node],
    constants: &BTreeMap<String, Tensor>,
    input: &str,
) -> Result<(Vec<Op>, String), ImportError> {
    let mut ops = Vec::new();
    let mut current = input.to_string();
    let mut used = vec![false; nodes.len()];
    loop {
        let consumers: Vec<usize> = (0..nodes.len())
            .filter(|&k| nodes[k].inputs.contains(&current))
            .collect();
        let k = match consumers[..] {
            [] => break,
            [k] => k,
            _ => {
                return Err(ImportError::Graph(format!(
                    "{current} feeds {} nodes ({}); an MLP is one chain",
                    consumers.len(),
                    consumers
                        .iter()
                        .map(|&k| nodes[k].name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                )));
            }
        };
        if used[k] {
            return Err(ImportError::Graph(format!(
                "it has a cycle through node {} ({})",
                nodes[k].name, nodes[k].op
            )));
        }
        used[k] = true;
        let n = &nodes[k];
        let unsupported = || ImportError::Unsupported {
            op: n.op.clone(),
            node: n.name.clone(),
        };
        // The node's other inputs are constants (the tensor it carries on is `current`).
        let others: Vec<&str> = n
            .inputs
            .iter()
            .filter(|i| **i != current && !i.is_empty())
            .map(String::as_str)
            .collect();
        let constant = |name: &str| {
            constants.get(name).ok_or_else(|| {
                ImportError::Graph(format!(
                    "{} {} reads {name}, which is neither the chain's tensor nor a constant",
                    n.op, n.name
                ))
            })
        };
        let first = n.inputs.first().map(String::as_str) == Some(current.as_str());
        let op = match n.op.as_str() {
            "Identity" | "Flatten" => None,
            // To float32, what the observation already is (SB3's `obs.float()`).
            "Cast" if n.ints.get("to") == Some(&(FLOAT as i64)) => None,
            "Relu" => Some(Op::Act(Activation::Relu)),
            "Tanh" => Some(Op::Act(Activation::Tanh)),
            "Sub" if first && others.len() == 1 => {
                Some(Op::Sub(vector(constant(others[0])?, others[0])?))
            }
            "Mul" if others.len() == 1 => Some(Op::Mul(vector(constant(others[0])?, others[0])?)),
            "Div" if first && others.len() == 1 => {
                Some(Op::Div(vector(constant(others[0])?, others[0])?))
            }
            "Add" if others.len() == 1 => Some(Op::Add(vector(constant(others[0])?, others[0])?)),
            "Clip" if first => {
                let bound = |k: usize, attr: &str, default: f32| -> Result<f32, ImportError> {
                    match n.inputs.get(k).filter(|s| !s.is_empty()) {
                        Some(name) => {
                            let t = constant(name)?;
                            match t.values[..] {
                                [v] => Ok(v),
                                _ => Err(ImportError::Tensor(format!(
                                    "{name}, a Clip bound, is not one value"
                                ))),
                            }
                        }
                        None => Ok(n.floats.get(attr).copied().unwrap_or(default)),
                    }
                };
                Some(Op::Clip(
                    bound(1, "min", f32::NEG_INFINITY)?,
                    bound(2, "max", f32::INFINITY)?,
                ))
            }
            "MatMul" if first && others.len() == 1 => {
                let w = constant(others[0])?;
                let [d_in, d_out] = w.dims[..] else {
                    return Err(ImportError::Tensor(format!(
                        "{}, MatMul's weights, is not 2-D",
                        others[0]
                    )));
                };
                Some(Op::Dense(w.values.clone(), d_in, d_out, None))
            }
            "Gemm" if first => Some(gemm(n, &others, &constant)?),
            _ => return Err(unsupported()),
        };
        if let Some(op) = op {
            ops.push(op);
        }
        let [out] = &n.outputs[..] else {
            return Err(ImportError::Graph(format!(
                "{} {} has {} outputs",
                n.op,
                n.name,
                n.outputs.len()
            )));
        };
        current = out.clone();
    }
    if let Some(k) = used.iter().position(|u| !u) {
        return Err(ImportError::Graph(format!(
            "node {} ({}) is off the chain from the input",
            nodes[k].name, nodes[k].op
        )));
    }
    Ok((ops, current))
}

/// A constant that broadcasts along the last axis: one value, or a shape of
/// ones but its last dimension (`[d]`, `[1, d]`); a `[d, 1]` constant would
/// broadcast across the batch instead, and is refused.
fn vector(t: &Tensor, name: &str) -> Result<Vec<f32>, ImportError> {
    let leading = t.dims.len().saturating_sub(1);
    if t.values.len() == 1 || t.dims[..leading].iter().all(|&d| d == 1) {
        Ok(t.values.clone())
    } else {
        Err(ImportError::Tensor(format!(
            "{name} has shape {:?}: a per-input constant is [d] or [1, d]",
            t.dims
        )))
    }
}

/// A `Gemm` node as a dense layer: `alpha = beta = 1`, `transA = 0`; a
/// `transB = 1` weight (`[d_out, d_in]`, PyTorch's `Linear`) is transposed.
fn gemm<'a>(
    n: &Node,
    others: &[&str],
    constant: &dyn Fn(&str) -> Result<&'a Tensor, ImportError>,
) -> Result<Op, ImportError> {
    let attr = |name: &str, want: f32| {
        let v = n.floats.get(name).copied().unwrap_or(want);
        if v == want {
            Ok(())
        } else {
            Err(ImportError::Graph(format!(
                "Gemm {} has {name} = {v} (1 is imported)",
                n.name
            )))
        }
    };
    attr("alpha", 1.0)?;
    attr("beta", 1.0)?;
    if n.ints.get("transA").copied().unwrap_or(0) != 0 {
        return Err(ImportError::Graph(format!(
            "Gemm {} has transA = 1",
            n.name
        )));
    }
    let trans_b = n.ints.get("transB").copied().unwrap_or(0) != 0;
    let (w, b) = match others {
        [w] => (constant(w)?, None),
        [w, b] => (constant(w)?, Some(constant(b)?)),
        _ => {
            return Err(ImportError::Graph(format!(
                "Gemm {} has {} inputs",
                n.name,
                others.len() + 1
            )));
        }
    };
    let [r, c] = w.dims[..] else {
        return Err(ImportError::Tensor(format!(
            "Gemm {}'s weights are not 2-D",
            n.name
        )));
    };
    let (d_in, d_out) = if trans_b { (c, r) } else { (r, c) };
    let weights = if trans_b {
        (0..d_in * d_out)
            .map(|k| w.values[(k % d_out) * d_in + k / d_out])
            .collect()
    } else {
        w.values.clone()
    };
    let bias = match b {
        Some(b) if b.values.len() == d_out => Some(vector(b, &format!("Gemm {}'s bias", n.name))?),
        Some(b) if b.values.len() == 1 => Some(vec![b.values[0]; d_out]),
        Some(_) => {
            return Err(ImportError::Tensor(format!(
                "Gemm {}'s bias is not {d_out} values",
                n.name
            )));
        }
        None => None,
    };
    Ok(Op::Dense(weights, d_in, d_out, bias))
}

/// The chain's operators as an MLP.
fn assemble(ops: Vec<Op>) -> Result<ImportedMlp, ImportError> {
    let mut ops = ops.into_iter().peekable();
    let graph = |why: String| ImportError::Graph(why);
    // The normalization, before the first layer.
    let (mut mean, mut scale, mut clip) = (None, None, 0.0f32);
    while let Some(op) = ops.next_if(|o| !matches!(o, Op::Dense(..))) {
        match op {
            Op::Sub(m) if mean.is_none() && scale.is_none() && clip == 0.0 => mean = Some(m),
            Op::Mul(s) if scale.is_none() && clip == 0.0 => scale = Some(s),
            // The runtime multiplies by an inverse std: one rounded division each.
            Op::Div(s) if scale.is_none() && clip == 0.0 => {
                scale = Some(s.iter().map(|x| 1.0 / x).collect())
            }
            Op::Clip(lo, hi) if clip == 0.0 && lo == -hi && hi > 0.0 && hi.is_finite() => clip = hi,
            other => {
                return Err(graph(format!(
                    "{} before the first layer is not a normalization (Sub a mean, Mul or Div a \
                     scale, a symmetric Clip, in that order)",
                    describe(&other)
                )));
            }
        }
    }
    let mut layers: Vec<(Vec<f32>, Vec<f32>)> = Vec::new();
    let (mut widths, mut activation) = (Vec::new(), None);
    let mut input_dim = None;
    let (mut after_last, mut last_was_activation) = (false, false);
    while let Some(op) = ops.next() {
        match op {
            Op::Dense(w, d_in, d_out, bias) if !after_last => {
                if let Some((_, b)) = layers.last() {
                    if b.len() != d_in {
                        return Err(graph(format!(
                            "a layer of {d_in} inputs follows one of {} outputs",
                            b.len()
                        )));
                    }
                    widths.push(d_in);
                }
                input_dim.get_or_insert(d_in);
                let mut b = bias.unwrap_or_else(|| vec![0.0; d_out]);
                while let Some(Op::Add(c)) = ops.next_if(|o| matches!(o, Op::Add(_))) {
                    match c.len() {
                        1 => b.iter_mut().for_each(|x| *x += c[0]),
                        n if n == d_out => b.iter_mut().zip(&c).for_each(|(x, c)| *x += c),
                        n => {
                            return Err(graph(format!(
                                "an Add of {n} values after a layer of {d_out}"
                            )));
                        }
                    }
                }
                layers.push((w, b));
                last_was_activation = false;
                match ops.next() {
                    Some(Op::Act(a)) => {
                        last_was_activation = true;
                        match activation {
                            None => activation = Some(a),
                            Some(x) if x == a => {}
                            Some(_) => return Err(graph("its hidden layers mix Relu and Tanh (a policy file has one activation)".into())),
                        }
                    }
                    None => break,
                    Some(Op::Clip(lo, hi)) if (lo, hi) == (-1.0, 1.0) => after_last = true,
                    Some(other) => {
                        return Err(graph(format!("{} after a dense layer", describe(&other))));
                    }
                }
            }
            other => {
                return Err(graph(format!(
                    "{} where a dense layer was expected",
                    describe(&other)
                )));
            }
        }
    }
    let Some(input_dim) = input_dim else {
        return Err(graph("it has no dense layer".into()));
    };
    if last_was_activation {
        // The output would not be linear.
        return Err(graph("it ends on an activation: the last layer of an actor's mean is linear (a Tanh-squashed output is not imported)".into()));
    }
    if layers.len() < 2 {
        return Err(graph(
            "one dense layer and no hidden layer (a policy file has 1 to 4 hidden layers)".into(),
        ));
    }
    let output_dim = layers.last().map_or(0, |(_, b)| b.len());
    let normalization = match (mean, scale) {
        (None, None) if clip == 0.0 => None,
        (m, s) => {
            let mean = m.unwrap_or_else(|| vec![0.0; input_dim]);
            let inv = s.unwrap_or_else(|| vec![1.0; input_dim]);
            let widen = |v: Vec<f32>, what: &str| match v.len() {
                1 => Ok(vec![v[0]; input_dim]),
                n if n == input_dim => Ok(v),
                n => Err(ImportError::Tensor(format!(
                    "the normalization's {what} has {n} values for {input_dim} inputs"
                ))),
            };
            let (mean, inv) = (widen(mean, "mean")?, widen(inv, "scale")?);
            if inv.iter().any(|x| !(x.is_finite() && *x > 0.0)) {
                return Err(ImportError::Tensor(
                    "the normalization's scale is not positive and finite everywhere".into(),
                ));
            }
            Some((mean, inv, clip))
        }
    };
    Ok(ImportedMlp {
        input_dim,
        hidden: widths,
        output_dim,
        activation: activation.unwrap_or(Activation::Relu),
        layers,
        normalization,
    })
}

fn describe(op: &Op) -> String {
    match op {
        Op::Sub(_) => "Sub".into(),
        Op::Mul(_) => "Mul".into(),
        Op::Div(_) => "Div".into(),
        Op::Clip(lo, hi) => format!("Clip({lo}, {hi})"),
        Op::Dense(..) => "a dense layer".into(),
        Op::Add(_) => "Add".into(),
        Op::Act(a) => format!("{a:?}"),
    }
}

/// The policy file of `mlps` flying `scenario` as `architecture`: one
/// network for C-GLIDE (its input the global state, its output 3N) and the
/// shared D-GLIDE actor (its input the local view and the N-value one-hot
/// UAV id, its output 3); for an actor per UAV, one network per UAV in UAV
/// order, or one that every UAV flies.
pub fn policy_file(
    mlps: &[ImportedMlp],
    scenario: &Scenario,
    architecture: Architecture,
) -> Result<Vec<u8>, ImportError> {
    let n = scenario.num_uavs;
    let shape = |why: String| ImportError::Shape(why);
    let obs_layout = architecture.obs_layout_for(scenario.rules.extends_observation());
    let obs_dim = obs_layout.dim(n, scenario.num_mines, scenario.num_targets);
    let want_in = architecture.input_dim(obs_dim, n);
    let want_out = architecture.action_dim(n);
    let count_ok = match architecture {
        Architecture::PerUav => mlps.len() == 1 || mlps.len() == n,
        _ => mlps.len() == 1,
    };
    if !count_ok {
        return Err(shape(format!(
            "{} networks for {architecture} on {n} UAVs (dglide: one, or one per UAV; otherwise one)",
            mlps.len()
        )));
    }
    let first = &mlps[0];
    for (k, m) in mlps.iter().enumerate() {
        if m.input_dim != want_in {
            return Err(shape(format!(
                "network {k} reads {} values; {architecture} on this scenario ({n}/{}/{} UAVs/mines/targets{}) reads {want_in}{}",
                m.input_dim,
                scenario.num_mines,
                scenario.num_targets,
                if obs_layout.has_mission() {
                    ", with the mission block"
                } else {
                    ""
                },
                if architecture == Architecture::Shared {
                    " (the local view, then the one-hot UAV id)"
                } else {
                    ""
                }
            )));
        }
        if m.output_dim != want_out {
            return Err(shape(format!(
                "network {k} writes {} values; {architecture} on {n} UAVs writes {want_out}",
                m.output_dim
            )));
        }
        if m.hidden != first.hidden
            || m.activation != first.activation
            || m.normalization != first.normalization
        {
            return Err(shape(format!(
                "network {k}'s hidden widths, activation or normalization differ from network 0's (one file holds one shape)"
            )));
        }
    }
    let actors_of: Vec<(u8, &ImportedMlp)> = match architecture {
        Architecture::PerUav => (0..n)
            .map(|i| (i as u8, &mlps[i.min(mlps.len() - 1)]))
            .collect(),
        _ => vec![(NO_UAV, first)],
    };
    let layers: Vec<Vec<LayerSpec>> = actors_of
        .iter()
        .map(|(_, m)| {
            m.layers
                .iter()
                .map(|(w, b)| LayerSpec { weight: w, bias: b })
                .collect()
        })
        .collect();
    let actors: Vec<ActorSpec> = actors_of
        .iter()
        .zip(&layers)
        .map(|((uav, _), layers)| ActorSpec { uav: *uav, layers })
        .collect();
    // The shared actor's normalization covers the observation, not the id.
    let normalization = first
        .normalization
        .as_ref()
        .map(|(mean, inv, clip)| Normalization {
            mean: &mean[..obs_dim],
            inv_std: &inv[..obs_dim],
            clip: *clip,
        });
    if let (Architecture::Shared, Some((mean, inv, clip))) = (architecture, &first.normalization) {
        let id_changed = mean[obs_dim..].iter().any(|&m| m != 0.0)
            || inv[obs_dim..].iter().any(|&s| s != 1.0)
            || (*clip > 0.0 && *clip < 1.0);
        if id_changed {
            return Err(shape("the normalization changes the one-hot UAV id (the runtime normalizes the observation alone)".into()));
        }
    }
    let spec = PolicySpec {
        architecture,
        activation: first.activation,
        obs_layout,
        obs_dim,
        num_uavs: n,
        num_targets: scenario.num_targets,
        num_mines: scenario.num_mines,
        hidden: &first.hidden,
        action_scale: scenario.max_accel_mps2,
        normalization,
        input: ActorInput::Observation,
        actors: &actors,
        precision: Precision::F32,
    };
    let mut bytes = vec![0u8; spec.encoded_len().map_err(ImportError::Encode)?];
    let len = spec.encode(&mut bytes).map_err(ImportError::Encode)?;
    bytes.truncate(len);
    Ok(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Mlp, Model};
    use crate::nets::NetLayout;
    use crate::protobuf::{bytes, fixed32, string, varint_field};
    use glide_policy_runtime::Policy;

    /// glide's own ONNX export read back: the policy file is the one exported,
    /// byte for byte (C-GLIDE; an actor per UAV from its UAVs' models).
    #[test]
    fn glides_own_onnx_comes_back_as_the_same_file() {
        let s = Scenario::paper_mission();
        for architecture in [Architecture::Joint, Architecture::PerUav] {
            let model = Mlp::new(NetLayout::new(&s, architecture, &[24, 16]));
            let params: Vec<f32> = model
                .init(3, -1.0)
                .iter()
                .enumerate()
                .map(|(k, w)| w + ((k % 13) as f32 - 6.0) / 64.0)
                .collect();
            let file = model
                .export(&params, s.max_accel_mps2, None, Precision::F32)
                .unwrap();
            let policy = Policy::parse(&file).unwrap();
            let mlps: Vec<ImportedMlp> = (0..policy.num_actors())
                .map(|k| {
                    let onnx = super::super::actor_model(&policy.actor(k).unwrap(), "t").unwrap();
                    read_mlp(&onnx).unwrap()
                })
                .collect();
            assert_eq!(mlps[0].hidden, [24, 16]);
            assert_eq!(
                policy_file(&mlps, &s, architecture).unwrap(),
                file,
                "{architecture}"
            );
        }
    }

    /// A model written as PyTorch writes `nn.Sequential(Linear, Tanh, Linear)`
    /// behind a baked-in normalization: `Sub`, `Div`, `Clip` with its bounds
    /// as inputs, `Gemm` with `transB = 1` (weights `[out, in]`).
    struct Torch {
        nodes: Vec<u8>,
        inits: Vec<u8>,
        count: usize,
        /// The last node's output: the graph's.
        last: String,
    }

    impl Torch {
        fn new() -> Self {
            Self {
                nodes: Vec::new(),
                inits: Vec::new(),
                count: 0,
                last: String::new(),
            }
        }

        fn tensor(&mut self, name: &str, dims: &[u64], values: &[f32]) {
            let mut t = Vec::new();
            for &d in dims {
                varint_field(&mut t, 1, d);
            }
            varint_field(&mut t, 2, FLOAT);
            string(&mut t, 8, name);
            // float_data, packed, as some exporters write it.
            let packed: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
            bytes(&mut t, 4, &packed);
            bytes(&mut self.inits, 5, &t);
        }

        fn node(
            &mut self,
            op: &str,
            inputs: &[&str],
            output: &str,
            ints: &[(&str, u64)],
            floats: &[(&str, f32)],
        ) {
            let mut n = Vec::new();
            for i in inputs {
                string(&mut n, 1, i);
            }
            string(&mut n, 2, output);
            string(&mut n, 3, &format!("/{op}_{}", self.count));
            string(&mut n, 4, op);
            for (name, v) in ints {
                let mut a = Vec::new();
                string(&mut a, 1, name);
                varint_field(&mut a, 3, *v);
                varint_field(&mut a, 20, 2);
                bytes(&mut n, 5, &a);
            }
            for (name, v) in floats {
                let mut a = Vec::new();
                string(&mut a, 1, name);
                fixed32(&mut a, 2, *v);
                varint_field(&mut a, 20, 1);
                bytes(&mut n, 5, &a);
            }
            self.count += 1;
            self.last = output.to_string();
            bytes(&mut self.nodes, 1, &n);
        }

        fn model(self) -> Vec<u8> {
            let mut g = self.nodes;
            g.extend_from_slice(&self.inits);
            let mut input = Vec::new();
            string(&mut input, 1, "obs");
            bytes(&mut g, 11, &input);
            let mut output = Vec::new();
            string(&mut output, 1, &self.last);
            bytes(&mut g, 12, &output);
            let mut m = Vec::new();
            varint_field(&mut m, 1, 8);
            bytes(&mut m, 7, &g);
            m
        }
    }

    /// The PyTorch-style actor for `d_in` inputs: normalization, 5 hidden
    /// Tanh units, 3 outputs; `extra` adds nodes after the last layer.
    fn torch_actor(d_in: usize, extra: impl FnOnce(&mut Torch)) -> (Vec<u8>, Vec<f32>, Vec<f32>) {
        let mut t = Torch::new();
        let mean: Vec<f32> = (0..d_in).map(|i| i as f32 / 64.0).collect();
        let std: Vec<f32> = (0..d_in).map(|i| 0.5 + (i % 3) as f32).collect();
        t.tensor("mean", &[d_in as u64], &mean);
        t.tensor("std", &[d_in as u64], &std);
        t.tensor("lo", &[], &[-5.0]);
        t.tensor("hi", &[], &[5.0]);
        // Linear(d_in, 5).weight is [5, d_in].
        let w0: Vec<f32> = (0..5 * d_in)
            .map(|k| ((k * 7 % 11) as f32 - 5.0) / 16.0)
            .collect();
        let w1: Vec<f32> = (0..3 * 5)
            .map(|k| ((k * 5 % 7) as f32 - 3.0) / 8.0)
            .collect();
        t.tensor("0.weight", &[5, d_in as u64], &w0);
        t.tensor("0.bias", &[5], &[0.0, 0.125, -0.125, 0.25, 0.5]);
        t.tensor("2.weight", &[3, 5], &w1);
        t.tensor("2.bias", &[3], &[0.0, -0.5, 0.25]);
        t.node("Sub", &["obs", "mean"], "c", &[], &[]);
        t.node("Div", &["c", "std"], "s", &[], &[]);
        t.node("Clip", &["s", "lo", "hi"], "n", &[], &[]);
        t.node(
            "Gemm",
            &["n", "0.weight", "0.bias"],
            "z0",
            &[("transB", 1)],
            &[("alpha", 1.0), ("beta", 1.0)],
        );
        t.node("Tanh", &["z0"], "h0", &[], &[]);
        t.node(
            "Gemm",
            &["h0", "2.weight", "2.bias"],
            "mean_out",
            &[("transB", 1)],
            &[],
        );
        extra(&mut t);
        (t.model(), w0, std)
    }

    #[test]
    fn a_pytorch_style_actor_is_read_as_its_mlp() {
        let d = 27;
        let (onnx, w0, std) = torch_actor(d, |_| {});
        let m = read_mlp(&onnx).unwrap();
        assert_eq!(
            (m.input_dim, m.hidden.clone(), m.output_dim),
            (d, vec![5], 3)
        );
        assert_eq!(m.activation, Activation::Tanh);
        // transB weights transposed: W[i][j] = weight[j][i].
        let (w, b) = &m.layers[0];
        for i in 0..d {
            for j in 0..5 {
                assert_eq!(w[i * 5 + j], w0[j * d + i]);
            }
        }
        assert_eq!(b, &[0.0, 0.125, -0.125, 0.25, 0.5]);
        let (mean, inv, clip) = m.normalization.clone().unwrap();
        assert_eq!(clip, 5.0);
        assert_eq!(mean[3], 3.0 / 64.0);
        assert_eq!(inv, std.iter().map(|s| 1.0 / s).collect::<Vec<_>>());
        // As a per-UAV D-GLIDE actor of a 2-UAV, 2-mine, 2-target scenario
        // (local view 27 values), every UAV flying it.
        let mut s = Scenario::paper();
        (s.num_uavs, s.num_mines, s.num_targets) = (2, 2, 2);
        let file = policy_file(std::slice::from_ref(&m), &s, Architecture::PerUav).unwrap();
        let p = Policy::parse(&file).unwrap();
        assert_eq!(p.num_actors(), 2);
        assert_eq!(p.header().activation, Activation::Tanh);
        // The wrong scenario names itself.
        let err = policy_file(&[m], &Scenario::paper(), Architecture::PerUav).unwrap_err();
        assert!(
            err.to_string().contains("reads 27 values") && err.to_string().contains("reads 53"),
            "{err}"
        );
    }

    #[test]
    fn what_is_not_an_mlp_actor_is_refused_by_name() {
        let d = 27;
        let (sigmoid, _, _) = torch_actor(d, |t| t.node("Sigmoid", &["mean_out"], "y", &[], &[]));
        let err = read_mlp(&sigmoid).unwrap_err();
        assert_eq!(
            err,
            ImportError::Unsupported {
                op: "Sigmoid".into(),
                node: "/Sigmoid_6".into()
            }
        );
        assert!(err.to_string().contains("operator Sigmoid"), "{err}");
        let (squashed, _, _) = torch_actor(d, |t| t.node("Tanh", &["mean_out"], "y", &[], &[]));
        assert!(
            read_mlp(&squashed)
                .unwrap_err()
                .to_string()
                .contains("ends on an activation")
        );
        let (clipped, _, _) = torch_actor(d, |t| {
            t.tensor("a", &[], &[-1.0]);
            t.tensor("b", &[], &[1.0]);
            t.node("Clip", &["mean_out", "a", "b"], "y", &[], &[]);
        });
        assert!(read_mlp(&clipped).is_ok());
        let (branch, _, _) = torch_actor(d, |t| t.node("Relu", &["h0"], "other", &[], &[]));
        assert!(
            read_mlp(&branch)
                .unwrap_err()
                .to_string()
                .contains("feeds 2 nodes")
        );
        let (scaled, _, _) = torch_actor(d, |t| {
            t.tensor("w", &[3, 3], &[1.0; 9]);
            t.node("Gemm", &["mean_out", "w"], "y", &[], &[("alpha", 2.0)]);
        });
        assert!(
            read_mlp(&scaled)
                .unwrap_err()
                .to_string()
                .contains("alpha = 2")
        );
        // A Cast to float32 (SB3's `obs.float()`) is passed over; to int64 it is refused.
        let (to_float, _, _) =
            torch_actor(d, |t| t.node("Cast", &["mean_out"], "y", &[("to", 1)], &[]));
        assert!(read_mlp(&to_float).is_ok());
        let (to_int, _, _) =
            torch_actor(d, |t| t.node("Cast", &["mean_out"], "y", &[("to", 7)], &[]));
        assert!(
            read_mlp(&to_int)
                .unwrap_err()
                .to_string()
                .contains("operator Cast")
        );
        assert!(matches!(
            read_mlp(&[0x0a, 0x05, 1]),
            Err(ImportError::Malformed(_))
        ));
    }

    /// A small chain by hand: `nodes` (op, inputs, output) after the input
    /// `obs` of 2 values, with a 2 x 2 weight `w`, biases `b`, and `m` of
    /// `m_dims`.
    fn chain(nodes: &[(&str, &[&str], &str)], m_dims: &[u64]) -> Vec<u8> {
        let mut t = Torch::new();
        t.tensor("w", &[2, 2], &[1.0, 0.5, -0.5, 1.0]);
        t.tensor("b", &[2], &[0.0, 0.25]);
        t.tensor("m", m_dims, &[0.5, -0.5]);
        t.tensor("lo", &[], &[-3.0]);
        t.tensor("hi", &[], &[3.0]);
        for (op, ins, out) in nodes {
            t.node(op, ins, out, &[], &[]);
        }
        t.model()
    }

    /// What the reviewer of the import found it took wrongly, now refused:
    /// a clip before the rest of the normalization, a cycle, a constant that
    /// would broadcast across the batch, a shape whose count overflows, and a
    /// chain that does not end at the graph's output.
    #[test]
    fn malformed_and_misordered_graphs_are_refused() {
        let dense: [(&str, &[&str], &str); 3] = [
            ("Gemm", &["x", "w", "b"], "z0"),
            ("Relu", &["z0"], "h0"),
            ("Gemm", &["h0", "w", "b"], "out"),
        ];
        let with = |prefix: &[(&'static str, &'static [&'static str], &'static str)], m: &[u64]| {
            let mut nodes = prefix.to_vec();
            nodes.extend_from_slice(&dense);
            read_mlp(&chain(&nodes, m))
        };
        assert!(
            with(
                &[
                    ("Sub", &["obs", "m"], "c"),
                    ("Clip", &["c", "lo", "hi"], "x")
                ],
                &[2]
            )
            .is_ok()
        );
        assert!(
            with(
                &[
                    ("Sub", &["obs", "m"], "c"),
                    ("Clip", &["c", "lo", "hi"], "x")
                ],
                &[1, 2]
            )
            .is_ok()
        );
        for op in ["Mul", "Div"] {
            let err = with(
                &[("Clip", &["obs", "lo", "hi"], "c"), (op, &["c", "m"], "x")],
                &[2],
            )
            .unwrap_err();
            assert!(
                err.to_string()
                    .contains(&format!("{op} before the first layer")),
                "{err}"
            );
        }
        let err = with(
            &[
                ("Clip", &["obs", "lo", "hi"], "c"),
                ("Sub", &["c", "m"], "x"),
            ],
            &[2],
        )
        .unwrap_err();
        assert!(
            err.to_string()
                .contains("Sub before the first layer is not a normalization"),
            "{err}"
        );
        let err = with(
            &[
                ("Sub", &["obs", "m"], "c"),
                ("Clip", &["c", "lo", "hi"], "x"),
            ],
            &[2, 1],
        )
        .unwrap_err();
        assert!(err.to_string().contains("[2, 1]"), "{err}");
        let cycle = read_mlp(&chain(
            &[("Identity", &["obs"], "x"), ("Identity", &["x"], "x")],
            &[2],
        ))
        .unwrap_err();
        assert!(cycle.to_string().contains("cycle"), "{cycle}");
        // A shape whose count overflows an index.
        let mut t = Torch::new();
        let mut huge = Vec::new();
        for d in [2u64, 1 << 62, 8] {
            varint_field(&mut huge, 1, d);
        }
        varint_field(&mut huge, 2, FLOAT);
        string(&mut huge, 8, "w");
        bytes(&mut huge, 9, &[0u8; 8]);
        bytes(&mut t.inits, 5, &huge);
        t.node("MatMul", &["obs", "w"], "y", &[], &[]);
        let err = read_mlp(&t.model()).unwrap_err();
        assert!(
            err.to_string().contains("more values than an index holds"),
            "{err}"
        );
        // The graph's output is an intermediate tensor.
        let mut t = Torch::new();
        t.tensor("w", &[2, 2], &[1.0; 4]);
        t.node("MatMul", &["obs", "w"], "z", &[], &[]);
        t.node("Relu", &["z"], "h", &[], &[]);
        t.node("MatMul", &["h", "w"], "y", &[], &[]);
        t.last = "z".into();
        let err = read_mlp(&t.model()).unwrap_err();
        assert!(
            err.to_string()
                .contains("not among the graph's outputs (z)"),
            "{err}"
        );
    }
}
