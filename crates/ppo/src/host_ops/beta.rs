//! The Beta head as three graph operations (spec §5): the concentrations α, β = softplus(z) + 1
//! of the actor's outputs, and the log-density and the entropy, each element's value and its
//! derivatives with respect to α and β in one host pass, where the composed versions took
//! about 80 tensor operations each for ln Γ's and ψ's series.
//!
//! ln Γ, ψ and ψ′ are computed in f64 with the shifted series of [`crate::special`] (z = x + 6),
//! accurate to far below f32 precision for the α, β > 1 the head produces.

use super::{binary, contiguous, f32s, flex, into_flex, strategy, to_autodiff};
use crate::distribution::BETA_EPS;
use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::{
    BalancedCheckpointing, CheckpointStrategy, NoCheckpointing,
};
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::flex::FlexTensor;
use burn::backend::{
    Autodiff, DispatchKindConversion, DispatchTensor, Flex, GradientCheckpointingStrategy,
};
use burn::tensor::Tensor;

const SHIFT: f64 = 6.0;
const HALF_LN_TWO_PI: f64 = 0.918_938_533_204_672_8;

/// ln Γ(x) for x > 0: Stirling's series at z = x + 6 less ln(x(x+1)…(x+5)).
fn ln_gamma(x: f64) -> f64 {
    let product: f64 = (0..6).map(|i| x + f64::from(i)).product();
    let z = x + SHIFT;
    let (inv, inv2) = (1.0 / z, 1.0 / (z * z));
    let series = inv * (1.0 / 12.0 + inv2 * (-1.0 / 360.0 + inv2 / 1260.0));
    (z - 0.5) * z.ln() - z + HALF_LN_TWO_PI + series - product.ln()
}

/// ψ(x) = d/dx ln Γ(x) for x > 0.
fn digamma(x: f64) -> f64 {
    let reciprocals: f64 = (0..6).map(|i| 1.0 / (x + f64::from(i))).sum();
    let z = x + SHIFT;
    let (inv, inv2) = (1.0 / z, 1.0 / (z * z));
    let series = inv2 * (-1.0 / 12.0 + inv2 * (1.0 / 120.0 - inv2 / 252.0));
    z.ln() - 0.5 * inv + series - reciprocals
}

/// ψ′(x) for x > 0.
fn trigamma(x: f64) -> f64 {
    let squares: f64 = (0..6).map(|i| (x + f64::from(i)).powi(-2)).sum();
    let inv = 1.0 / (x + SHIFT);
    let inv2 = inv * inv;
    let tail = 1.0 / 6.0 + inv2 * (-1.0 / 30.0 + inv2 * (1.0 / 42.0 - inv2 / 30.0));
    squares + inv * (1.0 + inv * (0.5 + inv * tail))
}

/// One element's value and its derivatives with respect to α and β.
type Term = fn(alpha: f64, beta: f64, u: f64) -> [f64; 3];

/// ln p(u) = (α−1) ln u + (β−1) ln(1−u) − ln B(α, β), u clamped to [ε, 1−ε];
/// ∂/∂α = ln u − ψ(α) + ψ(α+β), ∂/∂β = ln(1−u) − ψ(β) + ψ(α+β). The clamp and 1 − u are
/// taken in f32, as the sampled actions and the composed density have them: 1 − ε is
/// 1 − 1.0133e-6 in f32, and ln(1 − u) there differs from ln ε by 0.013.
fn log_density(alpha: f64, beta: f64, u: f64) -> [f64; 3] {
    let u = (u as f32).clamp(BETA_EPS, 1.0 - BETA_EPS);
    let (ln_u, ln_one_minus) = (f64::from(u).ln(), f64::from(1.0 - u).ln());
    let ln_b = ln_gamma(alpha) + ln_gamma(beta) - ln_gamma(alpha + beta);
    let psi_total = digamma(alpha + beta);
    [
        (alpha - 1.0) * ln_u + (beta - 1.0) * ln_one_minus - ln_b,
        ln_u - digamma(alpha) + psi_total,
        ln_one_minus - digamma(beta) + psi_total,
    ]
}

/// H = ln B(α, β) − (α−1)ψ(α) − (β−1)ψ(β) + (α+β−2)ψ(α+β);
/// ∂H/∂α = (α+β−2)ψ′(α+β) − (α−1)ψ′(α), ∂H/∂β likewise.
fn entropy(alpha: f64, beta: f64, _: f64) -> [f64; 3] {
    let total = alpha + beta;
    let ln_b = ln_gamma(alpha) + ln_gamma(beta) - ln_gamma(total);
    let shared = (total - 2.0) * trigamma(total);
    [
        ln_b - (alpha - 1.0) * digamma(alpha) - (beta - 1.0) * digamma(beta)
            + (total - 2.0) * digamma(total),
        shared - (alpha - 1.0) * trigamma(alpha),
        shared - (beta - 1.0) * trigamma(beta),
    ]
}

/// The Beta log-density of `actions` (distribution space), summed over the action dimensions:
/// `[batch]` from α, β and actions `[batch, act_dim]`.
pub fn log_prob(alpha: &Tensor<2>, beta: &Tensor<2>, actions: Tensor<2>) -> Tensor<1> {
    row_sums(alpha, beta, Some(actions), log_density)
}

/// The Beta entropy summed over the action dimensions, `[batch]`.
pub fn entropy_sum(alpha: &Tensor<2>, beta: &Tensor<2>) -> Tensor<1> {
    row_sums(alpha, beta, None, entropy)
}

fn row_sums(alpha: &Tensor<2>, beta: &Tensor<2>, u: Option<Tensor<2>>, term: Term) -> Tensor<1> {
    let u = u.map(|u| contiguous(into_flex(u.without_autodiff().into_dispatch())));
    let u = u.as_ref().map(f32s);
    let inputs = [alpha.clone().into_dispatch(), beta.clone().into_dispatch()];
    binary(RowSumBackward, inputs, |[a, b], keep| {
        let (values, derivatives) = evaluate([a, b], u, term, keep);
        let act_dim = a.layout().shape()[1];
        let state = keep.then_some(Derivatives {
            values: derivatives,
            act_dim,
        });
        (values, state)
    })
}

/// The concentrations `softplus(clamp(z, ±limit)) + 1` of the actor's raw outputs `z`, with
/// `limit` = [`crate::distribution::BETA_LOGIT_LIMIT`]: one elementwise operation whose
/// derivative σ(z) (0 where the clamp holds z) is kept for backward.
pub fn concentrations(z: Tensor<2>) -> Tensor<2> {
    let limit = crate::distribution::BETA_LOGIT_LIMIT as f32;
    let apply = |z: &FlexTensor, keep: bool| {
        let shape = z.layout().shape().clone();
        let z = f32s(z);
        let values = z
            .iter()
            .map(|&v| softplus(v.clamp(-limit, limit)) + 1.0)
            .collect();
        let derivatives = keep.then(|| {
            (z.iter())
                .map(|&v| if v.abs() <= limit { sigmoid(v) } else { 0.0 })
                .collect()
        });
        (flex(values, shape), derivatives)
    };
    let input = z.into_dispatch();
    match strategy(std::slice::from_ref(&input)) {
        None => Tensor::from_primitive::<Flex>(apply(&contiguous(into_flex(input)), false).0),
        Some(GradientCheckpointingStrategy::Disabled) => {
            elementwise::<NoCheckpointing>(input, apply)
        }
        Some(GradientCheckpointingStrategy::Balanced) => {
            elementwise::<BalancedCheckpointing>(input, apply)
        }
    }
}

/// ln(1 + eˣ), the identity above 20 as in burn's softplus.
fn softplus(x: f32) -> f32 {
    if x > 20.0 { x } else { x.exp().ln_1p() }
}

fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + (-x).exp())
}

/// Records an elementwise operation whose `apply` gives the values and, asked to, each
/// element's derivative.
fn elementwise<C: CheckpointStrategy>(
    input: DispatchTensor,
    apply: impl Fn(&FlexTensor, bool) -> (FlexTensor, Option<Vec<f32>>),
) -> Tensor<2>
where
    DispatchTensor: DispatchKindConversion<Autodiff<Flex, C>>,
{
    let (z, node) = to_autodiff::<C>(input).into_parts();
    let z = contiguous(z);
    let out = match ElementwiseBackward
        .prepare::<C>([node])
        .compute_bound()
        .stateful()
    {
        OpsKind::Tracked(prep) => {
            let (values, derivatives) = apply(&z, true);
            prep.finish(derivatives.expect("asked for"), values)
        }
        OpsKind::UnTracked(prep) => prep.finish(apply(&z, false).0),
    };
    Tensor::from_primitive::<Autodiff<Flex, C>>(out)
}

/// The backward step of an elementwise operation: ∂L/∂z = g · f′(z).
#[derive(Debug)]
struct ElementwiseBackward;

impl Backward<Flex, 1> for ElementwiseBackward {
    type State = Vec<f32>;

    fn backward(self, ops: Ops<Vec<f32>, 1>, grads: &mut Gradients, _: &mut Checkpointer) {
        let g = contiguous(grads.consume::<Flex>(&ops.node));
        if let [Some(parent)] = &ops.parents {
            let shape = g.layout().shape().clone();
            let grad = f32s(&g)
                .iter()
                .zip(&ops.state)
                .map(|(g, d)| g * d)
                .collect();
            grads.register::<Flex>(parent.id, flex(grad, shape));
        }
    }
}

/// Row sums of `term` over `[batch, act_dim]` and, with `keep`, each element's (∂/∂α, ∂/∂β).
fn evaluate(
    [alpha, beta]: [&FlexTensor; 2],
    u: Option<&[f32]>,
    term: Term,
    keep: bool,
) -> (FlexTensor, Vec<[f32; 2]>) {
    let [rows, act_dim] = alpha.layout().shape().dims::<2>();
    let (alpha, beta) = (f32s(alpha), f32s(beta));
    assert_eq!(
        alpha.len(),
        beta.len(),
        "Beta head: α and β differ in shape"
    );
    if let Some(u) = u {
        assert_eq!(
            u.len(),
            alpha.len(),
            "Beta head: actions differ in shape from α"
        );
    }
    let mut derivatives = Vec::with_capacity(if keep { alpha.len() } else { 0 });
    let mut sums = vec![0.0f32; rows];
    for (i, sum) in sums.iter_mut().enumerate() {
        let mut row = 0.0f64;
        for j in i * act_dim..(i + 1) * act_dim {
            let u = u.map_or(0.0, |u| f64::from(u[j]));
            let [value, d_alpha, d_beta] = term(f64::from(alpha[j]), f64::from(beta[j]), u);
            if keep {
                derivatives.push([d_alpha as f32, d_beta as f32]);
            }
            row += value;
        }
        *sum = row as f32;
    }
    (flex(sums, [rows]), derivatives)
}

/// The backward step of a row sum: ∂L/∂α[i, d] = g[i] · ∂term/∂α[i, d], and for β.
#[derive(Debug)]
struct RowSumBackward;

/// Each element's derivatives, row-major, and the row length.
#[derive(Clone, Debug)]
struct Derivatives {
    values: Vec<[f32; 2]>,
    act_dim: usize,
}

impl Backward<Flex, 2> for RowSumBackward {
    type State = Derivatives;

    fn backward(self, ops: Ops<Derivatives, 2>, grads: &mut Gradients, _: &mut Checkpointer) {
        let Derivatives { values, act_dim } = ops.state;
        let g = contiguous(grads.consume::<Flex>(&ops.node));
        let g = f32s(&g);
        let rows = values.len() / act_dim;
        for (k, parent) in ops.parents.iter().enumerate() {
            if let Some(parent) = parent {
                let grad = values
                    .iter()
                    .enumerate()
                    .map(|(i, d)| g[i / act_dim] * d[k])
                    .collect();
                grads.register::<Flex>(parent.id, flex(grad, [rows, act_dim]));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Γ(1) = Γ(2) = 1, Γ(½) = √π, Γ(10) = 9!, Γ(3.5) = 15√π/8; ψ(1) = −γ, ψ(½) = −γ − 2 ln 2,
    /// ψ(100) from tables; ψ′(1) = π²/6, ψ′(½) = π²/2, ψ′(2.5) and ψ′(31) from the Hurwitz
    /// zeta series.
    #[test]
    fn special_functions_match_known_values() {
        let (pi, gamma) = (std::f64::consts::PI, 0.577_215_664_901_532_9);
        for (x, want) in [
            (1.0, 0.0),
            (2.0, 0.0),
            (0.5, 0.5 * pi.ln()),
            (10.0, 362_880f64.ln()),
            (3.5, (15.0 * pi.sqrt() / 8.0).ln()),
            (100.0, 359.134_205_369_575_4),
        ] {
            assert!(
                (ln_gamma(x) - want).abs() < 1e-8 * want.abs().max(1.0),
                "ln Γ({x})"
            );
        }
        for (x, want) in [
            (1.0, -gamma),
            (0.5, -gamma - 2.0 * 2f64.ln()),
            (100.0, 4.600_161_852_738_087),
        ] {
            assert!((digamma(x) - want).abs() < 1e-8, "ψ({x}) = {}", digamma(x));
        }
        for (x, want) in [
            (1.0, pi * pi / 6.0),
            (0.5, pi * pi / 2.0),
            (2.5, 0.490_357_756_100_234_9),
            (31.0, 0.032_783_949_246_628_84),
        ] {
            assert!(
                (trigamma(x) - want).abs() < 1e-8 * want,
                "ψ′({x}) = {}",
                trigamma(x)
            );
        }
    }

    /// The derivatives the backward pass uses are those of the values: central differences of
    /// the log-density and the entropy in α and β agree with them.
    #[test]
    fn derivatives_are_the_values_central_differences() {
        for term in [log_density as Term, entropy] {
            for (a, b, u) in [(1.3, 4.0, 0.2), (7.5, 2.2, 0.9), (30.0, 30.0, 0.5)] {
                let [_, d_alpha, d_beta] = term(a, b, u);
                let h = 1e-6;
                let numeric_alpha = (term(a + h, b, u)[0] - term(a - h, b, u)[0]) / (2.0 * h);
                let numeric_beta = (term(a, b + h, u)[0] - term(a, b - h, u)[0]) / (2.0 * h);
                assert!(
                    (d_alpha - numeric_alpha).abs() < 1e-6,
                    "∂α at {a}, {b}, {u}"
                );
                assert!((d_beta - numeric_beta).abs() < 1e-6, "∂β at {a}, {b}, {u}");
            }
        }
    }
}
