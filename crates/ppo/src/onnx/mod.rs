//! `policy.onnx`: the deterministic policy of an export as one ONNX graph (opset
//! [`ONNX_OPSET`]), for robot programs that run their networks through an ONNX runtime
//! (onnxruntime, TensorRT, tract).
//!
//! The graph applies the operations of [`crate::saved::Policy::actions`] in the same precision
//! (the recipes in [`crate::export`]); the parity test holds the two to 1e-5:
//!
//! ```text
//!   observation [batch, obs_dim] f32
//!     ─► (x − mean) / √(var + ε) in f64, clipped to ±clip   (only with a normaliser)
//!     ─► Gemm ─► tanh | relu ─► … ─► Gemm                   (the actor)
//!     ─► Beta: clamp ±logit_limit, α, β = softplus + 1, mode (α − 1)/(α + β − 2), 0.5 if α = β = 1
//!        Gaussian: (clamp(mean, −1, 1) + 1) / 2
//!     ─► low + u (high − low)
//!   action [batch, act_dim] f32
//! ```
//!
//! The model's metadata holds the observation labels, the action box, the distribution and
//! the environment (keys [`META_OBSERVATION_LABELS`] and friends), so a runtime needs
//! nothing but the file.

mod proto;

use crate::distribution::DistributionKind;
use crate::export::ExportedPolicy;
use crate::policy::{Activation, DenseLayer};
use prost::Message;
use proto::{
    ATTRIBUTE_INT, AttributeProto, DOUBLE, Dimension, DimensionValue, FLOAT, GraphProto, INT64,
    ModelProto, NodeProto, OperatorSetIdProto, StringStringEntryProto, TensorProto,
    TensorShapeProto, TensorTypeProto, TypeProto, ValueInfoProto,
};

/// The ONNX file of an export.
pub const ONNX_FILE: &str = "policy.onnx";
/// The operator set the graph is written in (ONNX 1.12; checked with tract 0.23 and
/// onnxruntime 1.32).
pub const ONNX_OPSET: i64 = 17;
/// The IR version that goes with [`ONNX_OPSET`].
const IR_VERSION: i64 = 8;
/// The graph's input: raw observations, `[batch, obs_dim]` f32.
pub const ONNX_INPUT: &str = "observation";
/// The graph's output: environment actions, `[batch, act_dim]` f32.
pub const ONNX_OUTPUT: &str = "action";
/// Metadata key: the observation labels, a JSON array of strings in input order.
pub const META_OBSERVATION_LABELS: &str = "observation_labels";
/// Metadata key: the action box's lower bounds, a JSON array.
pub const META_ACTION_LOW: &str = "action_low";
/// Metadata key: the action box's upper bounds, a JSON array.
pub const META_ACTION_HIGH: &str = "action_high";
/// Metadata key: `beta` or `gaussian`.
pub const META_DISTRIBUTION: &str = "distribution";
/// Metadata key: the training environment's configuration, JSON.
pub const META_ENV: &str = "env";
/// Metadata key: environment steps the policy was trained for.
pub const META_TIMESTEPS: &str = "timesteps";

/// The ONNX model of `policy` (its description) with the actor `layers`, serialised.
pub(crate) fn policy_model(policy: &ExportedPolicy, layers: &[DenseLayer]) -> Vec<u8> {
    let mut graph = Graph::default();
    let mut h = ONNX_INPUT.to_string();
    if let Some(norm) = &policy.observation.normalization {
        let mean = graph.constant_f64("obs_mean", &norm.mean);
        let std: Vec<f64> = norm.var.iter().map(|v| (v + norm.epsilon).sqrt()).collect();
        let std = graph.constant_f64("obs_std", &std);
        let x = graph.cast(&h, DOUBLE);
        let centred = graph.node("Sub", &[&x, &mean]);
        let z = graph.node("Div", &[&centred, &std]);
        let z = graph.cast(&z, FLOAT);
        h = graph.clip(&z, norm.clip as f32);
    }
    let last = layers.len() - 1;
    for (i, layer) in layers.iter().enumerate() {
        let w = graph.constant_f32(
            &format!("actor.{i}.weight"),
            &[layer.outputs, layer.inputs],
            &layer.weight,
        );
        let b = graph.constant_f32(&format!("actor.{i}.bias"), &[layer.outputs], &layer.bias);
        h = graph.node_with("Gemm", &[&h, &w, &b], &[("transB", 1)]);
        if i < last {
            let op = match policy.network.activation {
                Activation::Tanh => "Tanh",
                Activation::Relu => "Relu",
            };
            h = graph.node(op, &[&h]);
        }
    }
    let unit = match policy.distribution {
        DistributionKind::Beta => {
            let limit = policy.network.logit_limit.unwrap_or(f64::INFINITY) as f32;
            let logits = graph.clip(&h, limit);
            beta_mode(&mut graph, &logits, policy.action.dim)
        }
        DistributionKind::Gaussian => {
            let clipped = graph.clip(&h, 1.0);
            let one = graph.scalar("one", 1.0);
            let half = graph.scalar("half", 0.5);
            let shifted = graph.node("Add", &[&clipped, &one]);
            graph.node("Mul", &[&half, &shifted])
        }
    };
    let low = &policy.action.low;
    let range: Vec<f32> = low
        .iter()
        .zip(&policy.action.high)
        .map(|(l, h)| h - l)
        .collect();
    let low = graph.constant_f32("action_low", &[low.len()], low);
    let range = graph.constant_f32("action_range", &[range.len()], &range);
    let scaled = graph.node("Mul", &[&unit, &range]);
    let action = graph.node("Add", &[&low, &scaled]);
    graph.rename_output(&action, ONNX_OUTPUT);
    graph.into_model(policy).encode_to_vec()
}

/// The Beta mode of the clamped logits `y` (`[batch, 2 dim]`), as in
/// [`crate::distribution::ActionDistribution::mode`].
fn beta_mode(graph: &mut Graph, y: &str, dim: usize) -> String {
    let one = graph.scalar("one", 1.0);
    let two = graph.scalar("two", 2.0);
    let half = graph.scalar("half", 0.5);
    let zero = graph.scalar("zero", 0.0);
    let parameter = |graph: &mut Graph, name: &str, from: usize| {
        let starts = graph.constant_i64(&format!("{name}_start"), &[from as i64]);
        let ends = graph.constant_i64(&format!("{name}_end"), &[(from + dim) as i64]);
        let axes = graph.constant_i64(&format!("{name}_axis"), &[1]);
        let logits = graph.node("Slice", &[y, &starts, &ends, &axes]);
        let soft = graph.node("Softplus", &[&logits]);
        graph.node("Add", &[&soft, &one])
    };
    let alpha = parameter(graph, "alpha", 0);
    let beta = parameter(graph, "beta", dim);
    let sum = graph.node("Add", &[&alpha, &beta]);
    let spread = graph.node("Sub", &[&sum, &two]);
    let above = graph.node("Sub", &[&alpha, &one]);
    let mode = graph.node("Div", &[&above, &spread]);
    // α = β = 1 has no single mode: the middle, as the burn policy takes.
    let uniform = graph.node("LessOrEqual", &[&spread, &zero]);
    graph.node("Where", &[&uniform, &half, &mode])
}

/// A graph under construction: nodes in order (each output named after its op and place) and
/// the constants they read.
#[derive(Default)]
struct Graph {
    nodes: Vec<NodeProto>,
    constants: Vec<TensorProto>,
}

impl Graph {
    /// Appends `op` on `inputs` and returns the name of its output.
    fn node(&mut self, op: &str, inputs: &[&str]) -> String {
        self.node_with(op, inputs, &[])
    }

    /// Appends `op` with integer attributes and returns the name of its output.
    fn node_with(&mut self, op: &str, inputs: &[&str], attributes: &[(&str, i64)]) -> String {
        let name = format!("{}_{}", op.to_lowercase(), self.nodes.len());
        self.nodes.push(NodeProto {
            input: inputs.iter().map(|s| s.to_string()).collect(),
            output: vec![name.clone()],
            name: name.clone(),
            op_type: op.into(),
            attribute: attributes
                .iter()
                .map(|&(name, i)| AttributeProto {
                    name: name.into(),
                    i,
                    r#type: ATTRIBUTE_INT,
                })
                .collect(),
        });
        name
    }

    /// `x` converted to the element type `to`.
    fn cast(&mut self, x: &str, to: i32) -> String {
        self.node_with("Cast", &[x], &[("to", i64::from(to))])
    }

    /// `x` clipped to `±bound` (f32 bounds).
    fn clip(&mut self, x: &str, bound: f32) -> String {
        let name = format!("clip_bound_{}", self.constants.len());
        let low = self.scalar(&format!("{name}_low"), -bound);
        let high = self.scalar(&format!("{name}_high"), bound);
        self.node("Clip", &[x, &low, &high])
    }

    /// A 0-d f32 constant named `name` (reused if it exists).
    fn scalar(&mut self, name: &str, value: f32) -> String {
        if self.constants.iter().any(|c| c.name == name) {
            return name.into();
        }
        self.constant(name, &[], FLOAT, value.to_le_bytes().to_vec())
    }

    fn constant_f32(&mut self, name: &str, dims: &[usize], values: &[f32]) -> String {
        let raw = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        self.constant(name, dims, FLOAT, raw)
    }

    fn constant_f64(&mut self, name: &str, values: &[f64]) -> String {
        let raw = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        self.constant(name, &[values.len()], DOUBLE, raw)
    }

    fn constant_i64(&mut self, name: &str, values: &[i64]) -> String {
        let raw = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        self.constant(name, &[values.len()], INT64, raw)
    }

    fn constant(&mut self, name: &str, dims: &[usize], data_type: i32, raw: Vec<u8>) -> String {
        self.constants.push(TensorProto {
            dims: dims.iter().map(|&d| d as i64).collect(),
            data_type,
            name: name.into(),
            raw_data: raw,
        });
        name.into()
    }

    /// Gives the value `from` (the last node's output) the graph output's name.
    fn rename_output(&mut self, from: &str, to: &str) {
        let node = self.nodes.last_mut().expect("a policy graph has nodes");
        debug_assert_eq!(node.output[0], from);
        node.output[0] = to.into();
    }

    /// The model: this graph between the typed input and output, with `policy`'s metadata.
    fn into_model(self, policy: &ExportedPolicy) -> ModelProto {
        let tensor = |name: &str, size: usize, doc: String| ValueInfoProto {
            name: name.into(),
            r#type: Some(TypeProto {
                tensor_type: Some(TensorTypeProto {
                    elem_type: FLOAT,
                    shape: Some(TensorShapeProto {
                        dim: vec![
                            Dimension {
                                value: Some(DimensionValue::DimParam("batch".into())),
                            },
                            Dimension {
                                value: Some(DimensionValue::DimValue(size as i64)),
                            },
                        ],
                    }),
                }),
            }),
            doc_string: doc,
        };
        let labels = &policy.observation.labels;
        let json = |value: serde_json::Value| value.to_string();
        let meta = [
            (META_OBSERVATION_LABELS, json(serde_json::json!(labels))),
            (META_ACTION_LOW, json(serde_json::json!(policy.action.low))),
            (
                META_ACTION_HIGH,
                json(serde_json::json!(policy.action.high)),
            ),
            (META_DISTRIBUTION, policy.distribution.name().to_string()),
            (META_ENV, json(serde_json::json!(policy.env))),
            (META_TIMESTEPS, policy.timesteps.to_string()),
        ];
        ModelProto {
            ir_version: IR_VERSION,
            producer_name: "footstep-rl".into(),
            producer_version: env!("CARGO_PKG_VERSION").into(),
            doc_string: policy.recipe.clone(),
            graph: Some(GraphProto {
                node: self.nodes,
                name: "policy".into(),
                initializer: self.constants,
                doc_string: "the deterministic footstep policy".into(),
                input: vec![tensor(
                    ONNX_INPUT,
                    policy.observation.dim,
                    format!("raw observations: {}", labels.join(", ")),
                )],
                output: vec![tensor(
                    ONNX_OUTPUT,
                    policy.action.dim,
                    "environment actions, inside the action box".into(),
                )],
            }),
            opset_import: vec![OperatorSetIdProto {
                domain: String::new(),
                version: ONNX_OPSET,
            }],
            metadata_props: meta
                .into_iter()
                .map(|(key, value)| StringStringEntryProto {
                    key: key.into(),
                    value,
                })
                .collect(),
        }
    }
}
