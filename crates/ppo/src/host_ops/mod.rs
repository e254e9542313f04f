//! Operations of the policy that run on the host's f32 buffers of burn's Flex backend, each one
//! node of the autodiff graph with a hand-written backward pass (issue 19). A PPO minibatch of
//! burn operations cost about 1 100 backend operations, each allocating and each recorded on the
//! tape, for networks whose matrix multiplies are a few per cent of that time; these operations
//! do whole networks, or a whole distribution term, in one pass.
//!
//! - [`mlp`]: the actor's and critic's multilayer perceptrons;
//! - [`beta`]: the Beta head's concentrations, log-density and entropy, with ln Γ, ψ and ψ′
//!   in f64;
//! - [`gaussian`]: the Gaussian head's log-density;
//! - [`ppo_loss`]: PPO's loss of a minibatch, its clipped surrogate and value terms;
//! - [`helper`]: the thread beside an update that runs one of two networks' passes.
//!
//! Parameters stay burn `Param`s: a backward pass registers each tracked input's gradient
//! under its graph node, so `GradientsParams`, the gradient clipping and the optimiser see what
//! the composed operations would give them. Tensors of another backend (ndarray) keep the
//! composed operations ([`on_flex`] tells them apart).

pub mod beta;
pub mod gaussian;
pub mod helper;
pub mod mlp;
pub mod ppo_loss;

use burn::backend::autodiff::checkpoint::strategy::{
    BalancedCheckpointing, CheckpointStrategy, NoCheckpointing,
};
use burn::backend::autodiff::ops::{Backward, OpsKind};
use burn::backend::flex::FlexTensor;
use burn::backend::tensor::FloatTensor;
use burn::backend::{
    Autodiff, AutodiffBackend, DispatchAutodiffContext, DispatchKindConversion, DispatchTensor,
    DispatchTensorKind, Flex, GradientCheckpointingStrategy,
};
use burn::tensor::{DType, Shape, Tensor, TensorData};

/// The autodiff primitive of the Flex backend (one type for every checkpointing strategy).
type AdPrim = FloatTensor<Autodiff<Flex>>;

/// Whether `t` lives on the Flex backend (plain or autodiff), which these operations need.
pub fn on_flex<const D: usize>(t: &Tensor<D>) -> bool {
    fn kind_is_flex(kind: &DispatchTensorKind) -> bool {
        #[allow(unreachable_patterns)] // only Flex and Autodiff exist without `ndarray`
        match kind {
            DispatchTensorKind::Flex(_) => true,
            DispatchTensorKind::Autodiff(inner) => kind_is_flex(inner),
            _ => false,
        }
    }
    kind_is_flex(&t.clone().into_dispatch().kind)
}

/// Σ x² over a plain Flex tensor's values, summed in f64 on the host (a gradient's share of
/// the global norm in one pass, where burn's `square().sum()` is two operations and a read);
/// `None` for other tensors.
pub fn squared_sum<const D: usize>(t: &Tensor<D>) -> Option<f64> {
    let t = t.clone().into_dispatch();
    if !matches!(t.kind, DispatchTensorKind::Flex(_)) {
        return None;
    }
    let t = contiguous(into_flex(t));
    Some(f32s(&t).iter().map(|&x| f64::from(x) * f64::from(x)).sum())
}

/// The autodiff strategy of the first input on an autodiff device; `None` when all are plain.
fn strategy(inputs: &[DispatchTensor]) -> Option<GradientCheckpointingStrategy> {
    inputs.iter().find_map(|t| match t.autodiff {
        DispatchAutodiffContext::Enabled(s) => Some(s),
        DispatchAutodiffContext::Disabled => None,
    })
}

/// An input as an autodiff primitive of strategy `C`; a plain-device input becomes a constant
/// of the operation, as in burn's own operations.
fn to_autodiff<C: CheckpointStrategy>(t: DispatchTensor) -> AdPrim
where
    DispatchTensor: DispatchKindConversion<Autodiff<Flex, C>>,
{
    match t.autodiff {
        DispatchAutodiffContext::Disabled => {
            <Autodiff<Flex, C> as AutodiffBackend>::from_inner(into_flex(t))
        }
        DispatchAutodiffContext::Enabled(_) => {
            <DispatchTensor as DispatchKindConversion<Autodiff<Flex, C>>>::try_into_backend(t)
                .unwrap_or_else(|e| panic!("host operation: {e}"))
                .float()
        }
    }
}

fn into_flex(t: DispatchTensor) -> FlexTensor {
    <DispatchTensor as DispatchKindConversion<Flex>>::try_into_backend(t)
        .unwrap_or_else(|e| panic!("host operation: Flex tensors only: {e}"))
        .float()
}

/// `t` as a contiguous f32 buffer (broadcast views from `sum`'s backward are copied).
fn contiguous(t: FlexTensor) -> FlexTensor {
    assert_eq!(t.dtype(), DType::F32, "host operation: f32 tensors only");
    if t.as_slice::<f32>().is_some() {
        t
    } else {
        t.to_contiguous()
    }
}

fn f32s(t: &FlexTensor) -> &[f32] {
    t.as_slice::<f32>().expect("a contiguous f32 tensor")
}

fn flex<S: Into<Shape>>(values: Vec<f32>, shape: S) -> FlexTensor {
    FlexTensor::from_data(TensorData::new(values, shape))
}

/// A host operation of two inputs, recorded on the graph when one of them is tracked:
/// `compute` gives the output from the inputs' contiguous buffers and, when asked to, the
/// state that `op`'s backward step needs.
fn binary<const D: usize, B>(
    op: B,
    inputs: [DispatchTensor; 2],
    compute: impl FnOnce([&FlexTensor; 2], bool) -> (FlexTensor, Option<B::State>),
) -> Tensor<D>
where
    B: Backward<Flex, 2>,
{
    match strategy(&inputs) {
        None => {
            let [a, b] = inputs.map(|t| contiguous(into_flex(t)));
            Tensor::from_primitive::<Flex>(compute([&a, &b], false).0)
        }
        Some(GradientCheckpointingStrategy::Disabled) => {
            binary_on_autodiff::<NoCheckpointing, D, B>(op, inputs, compute)
        }
        Some(GradientCheckpointingStrategy::Balanced) => {
            binary_on_autodiff::<BalancedCheckpointing, D, B>(op, inputs, compute)
        }
    }
}

fn binary_on_autodiff<C: CheckpointStrategy, const D: usize, B: Backward<Flex, 2>>(
    op: B,
    inputs: [DispatchTensor; 2],
    compute: impl FnOnce([&FlexTensor; 2], bool) -> (FlexTensor, Option<B::State>),
) -> Tensor<D>
where
    DispatchTensor: DispatchKindConversion<Autodiff<Flex, C>>,
{
    let [(a, node_a), (b, node_b)] = inputs.map(|t| {
        let (t, node) = to_autodiff::<C>(t).into_parts();
        (contiguous(t), node)
    });
    let out = match op.prepare::<C>([node_a, node_b]).compute_bound().stateful() {
        OpsKind::Tracked(prep) => {
            let (out, state) = compute([&a, &b], true);
            prep.finish(state.expect("the state asked for"), out)
        }
        OpsKind::UnTracked(prep) => prep.finish(compute([&a, &b], false).0),
    };
    Tensor::from_primitive::<Autodiff<Flex, C>>(out)
}
