//! Export of a policy for robot-side programs: the deterministic actor as safetensors weights
//! plus a JSON description that says everything needed to run it without this project.
//!
//! An export directory holds
//! - `policy.safetensors`: the actor's layers as f32 tensors `actor.{i}.weight` (shape
//!   `[outputs, inputs]`, the PyTorch / ONNX convention) and `actor.{i}.bias` (`[outputs]`);
//! - `policy.onnx`: the same deterministic policy as one ONNX graph, normalisation and action
//!   scaling included (see [`crate::onnx`]);
//! - `policy.json`: [`ExportedPolicy`] — the observation layout and normaliser statistics, the
//!   layers in order, the activation, the distribution and the action scaling, plus the
//!   recipe of the forward pass in words (see [`RECIPE_BETA`] and [`RECIPE_GAUSSIAN`]).
//!
//! The critic and the Gaussian head's log σ are left out: a deterministic policy needs neither.

use crate::distribution::{BETA_LOGIT_LIMIT, DistributionKind};
use crate::normalize::CLIP_OBS;
use crate::policy::{Activation, ActorCritic};
use crate::saved::{PolicyIoError, PolicyMeta};
use safetensors::tensor::{Dtype, TensorView};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The value of the export description's `format` field.
pub const EXPORT_FORMAT: &str = "footstep-rl exported policy";
/// The weights file of an export.
pub const EXPORT_WEIGHTS_FILE: &str = "policy.safetensors";
/// The description file of an export.
pub const EXPORT_META_FILE: &str = "policy.json";
/// The ε under the square root of the observation normalisation.
pub const NORMALIZATION_EPSILON: f64 = 1e-8;

/// How a Beta policy's deterministic action is computed, stated in the description.
pub const RECIPE_BETA: &str = "z = clip((obs - mean) / sqrt(var + epsilon), -clip, clip) \
(skip if normalization is null); h = activation(W h + b) for every layer but the last, \
y = W h + b for the last; y = clamp(y, -logit_limit, logit_limit); \
alpha = softplus(y[0..dim]) + 1, beta = softplus(y[dim..2 dim]) + 1; \
u = (alpha - 1) / (alpha + beta - 2) (the Beta mode; u = 0.5 where alpha + beta - 2 <= 0, \
i.e. alpha = beta = 1); action = low + u (high - low)";
/// How a Gaussian policy's deterministic action is computed, stated in the description.
pub const RECIPE_GAUSSIAN: &str = "z = clip((obs - mean) / sqrt(var + epsilon), -clip, clip) \
(skip if normalization is null); h = activation(W h + b) for every layer but the last, \
y = W h + b for the last (the Gaussian mean); u = (clamp(y, -1, 1) + 1) / 2; \
action = low + u (high - low)";

/// `policy.json` of an export.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExportedPolicy {
    /// Always [`EXPORT_FORMAT`].
    pub format: String,
    /// Format version, 1.
    pub version: u32,
    /// The weights file, relative to this description.
    pub weights: String,
    /// The environment the policy was trained on.
    pub env: env::EnvConfig,
    /// Environment steps the policy was trained for.
    pub timesteps: u64,
    /// What the policy reads.
    pub observation: ObservationDescription,
    /// The actor network.
    pub network: NetworkDescription,
    /// `beta` or `gaussian`.
    pub distribution: DistributionKind,
    /// What the policy writes.
    pub action: ActionDescription,
    /// The forward pass in words.
    pub recipe: String,
}

/// The observation vector and its normalisation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObservationDescription {
    /// Number of values.
    pub dim: usize,
    /// What each value is, in order.
    pub labels: Vec<String>,
    /// The running statistics frozen at export, if the policy was trained with them.
    pub normalization: Option<NormalizationDescription>,
}

/// `z = clip((x − mean) / √(var + epsilon), −clip, clip)`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NormalizationDescription {
    /// Mean per value.
    pub mean: Vec<f64>,
    /// Variance per value.
    pub var: Vec<f64>,
    /// Added to the variance.
    pub epsilon: f64,
    /// Bound of the normalised values.
    pub clip: f64,
}

/// The actor's layers and activation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NetworkDescription {
    /// The activation after every layer but the last.
    pub activation: Activation,
    /// The layers, input first.
    pub layers: Vec<LayerDescription>,
    /// Beta only: the last layer's outputs are clamped to ±this before softplus.
    pub logit_limit: Option<f64>,
}

/// One dense layer `y = W x + b` and where its tensors are.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LayerDescription {
    /// Name of `W` (`[outputs, inputs]`) in the weights file.
    pub weight: String,
    /// Name of `b` (`[outputs]`) in the weights file.
    pub bias: String,
    /// Input size.
    pub inputs: usize,
    /// Output size.
    pub outputs: usize,
}

/// The action vector's size and box.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ActionDescription {
    /// Number of values.
    pub dim: usize,
    /// Lower bound per value.
    pub low: Vec<f32>,
    /// Upper bound per value.
    pub high: Vec<f32>,
}

/// Writes the deterministic part of `model` into `out` (created if needed), each file
/// atomically; `labels` names the observation values and must have one label per value.
pub(crate) fn export(
    model: &ActorCritic,
    meta: &PolicyMeta,
    labels: Vec<String>,
    out: &Path,
) -> Result<ExportedPolicy, PolicyIoError> {
    let spec = model.spec();
    let format_error = |message: String| PolicyIoError::Format {
        path: out.to_path_buf(),
        message,
    };
    if labels.len() != spec.obs_dim {
        return Err(format_error(format!(
            "{} observation labels for a policy that reads {} values",
            labels.len(),
            spec.obs_dim
        )));
    }
    let layers = model.actor().dense_layers();
    let names: Vec<(String, String)> = (0..layers.len())
        .map(|i| (format!("actor.{i}.weight"), format!("actor.{i}.bias")))
        .collect();
    let bytes = |values: &[f32]| values.iter().flat_map(|v| v.to_le_bytes()).collect();
    let data: Vec<(String, Vec<usize>, Vec<u8>)> = layers
        .iter()
        .zip(&names)
        .flat_map(|(layer, (w, b))| {
            [
                (
                    w.clone(),
                    vec![layer.outputs, layer.inputs],
                    bytes(&layer.weight),
                ),
                (b.clone(), vec![layer.outputs], bytes(&layer.bias)),
            ]
        })
        .collect();
    let views = data
        .iter()
        .map(|(name, shape, raw)| {
            TensorView::new(Dtype::F32, shape.clone(), raw).map(|view| (name.clone(), view))
        })
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| format_error(e.to_string()))?;
    let weights = safetensors::serialize(views, None).map_err(|e| format_error(e.to_string()))?;

    let description = ExportedPolicy {
        format: EXPORT_FORMAT.into(),
        version: 1,
        weights: EXPORT_WEIGHTS_FILE.into(),
        env: meta.env,
        timesteps: meta.timesteps,
        observation: ObservationDescription {
            dim: spec.obs_dim,
            labels,
            normalization: meta.normalizer.as_ref().map(|n| NormalizationDescription {
                mean: n.mean.clone(),
                var: n.var.clone(),
                epsilon: NORMALIZATION_EPSILON,
                clip: f64::from(CLIP_OBS),
            }),
        },
        network: NetworkDescription {
            activation: spec.activation,
            layers: layers
                .iter()
                .zip(names)
                .map(|(layer, (weight, bias))| LayerDescription {
                    weight,
                    bias,
                    inputs: layer.inputs,
                    outputs: layer.outputs,
                })
                .collect(),
            logit_limit: (spec.distribution == DistributionKind::Beta).then_some(BETA_LOGIT_LIMIT),
        },
        distribution: spec.distribution,
        action: ActionDescription {
            dim: spec.act_dim,
            low: spec.action_low.clone(),
            high: spec.action_high.clone(),
        },
        recipe: match spec.distribution {
            DistributionKind::Beta => RECIPE_BETA,
            DistributionKind::Gaussian => RECIPE_GAUSSIAN,
        }
        .into(),
    };
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| PolicyIoError::Io { path, source }
    };
    std::fs::create_dir_all(out).map_err(io(out))?;
    let weights_path = out.join(EXPORT_WEIGHTS_FILE);
    env::files::write_atomic(&weights_path, &weights).map_err(io(&weights_path))?;
    let onnx_path = out.join(crate::onnx::ONNX_FILE);
    let onnx = crate::onnx::policy_model(&description, &layers);
    env::files::write_atomic(&onnx_path, &onnx).map_err(io(&onnx_path))?;
    let meta_path = out.join(EXPORT_META_FILE);
    let json = serde_json::to_vec_pretty(&description).expect("export description serialises");
    env::files::write_atomic(&meta_path, &json).map_err(io(&meta_path))?;
    Ok(description)
}
