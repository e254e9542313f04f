//! The actor's and critic's multilayer perceptrons as one graph operation: the forward pass
//! and its backward run on host buffers, a layer costing one matrix multiply and one pass over
//! its activations instead of a dozen burn operations. Several networks on the same input (the
//! actor and the critic of a minibatch) make one operation whose networks run on both cores.

use super::{AdPrim, contiguous, f32s, flex, helper, into_flex, strategy, to_autodiff};
use crate::policy::Activation;
use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::{
    BalancedCheckpointing, CheckpointStrategy, NoCheckpointing,
};
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, NodeGuard, Ops, OpsKind};
use burn::backend::flex::FlexTensor;
use burn::backend::{
    Autodiff, DispatchKindConversion, DispatchTensor, Flex, GradientCheckpointingStrategy,
};
use burn::tensor::Tensor;

/// The smallest batch whose networks run in parallel on rayon's threads, outside an update's
/// [`helper`]: below it a network's pass (about 30 µs at 64 rows of 64 units) is shorter than
/// a sleeping rayon thread takes to wake up, and handing it over made stable-baselines3's
/// minibatch of 64 slower (0.80–0.86 ms a step against 0.55 ms), where 512 rows gain
/// (3.09 → 2.00 ms).
const PARALLEL_BATCH: usize = 256;

/// One network's layers: weight `[inputs, outputs]` and bias `[outputs]`, as burn's `Linear`
/// stores them.
pub type Layers = [(Tensor<2>, Tensor<1>)];

/// `x` `[batch, inputs]` through each of `nets`, `activation` after every layer but the last;
/// the networks' outputs side by side, `[batch, Σ outputs]`. One graph node on an autodiff
/// device; plain host arithmetic on the inference device.
pub fn forward(x: Tensor<2>, nets: &[&Layers], activation: Activation) -> Tensor<2> {
    let depths: Vec<usize> = nets.iter().map(|n| n.len()).collect();
    assert!(
        depths.iter().all(|&d| d > 0),
        "fused MLP: a network without layers"
    );
    let mut inputs = vec![x.into_dispatch()];
    for (w, b) in nets.iter().flat_map(|n| n.iter()) {
        inputs.push(w.clone().into_dispatch());
        inputs.push(b.clone().into_dispatch());
    }
    let op = MlpBackward { activation, depths };
    match strategy(&inputs) {
        None => {
            let prims: Vec<FlexTensor> = (inputs.into_iter())
                .map(|t| contiguous(into_flex(t)))
                .collect();
            Tensor::from_primitive::<Flex>(op.forward_host(&prims, false).0)
        }
        Some(GradientCheckpointingStrategy::Disabled) => on_autodiff::<NoCheckpointing>(inputs, op),
        Some(GradientCheckpointingStrategy::Balanced) => {
            on_autodiff::<BalancedCheckpointing>(inputs, op)
        }
    }
}

fn on_autodiff<C: CheckpointStrategy>(inputs: Vec<DispatchTensor>, op: MlpBackward) -> Tensor<2>
where
    DispatchTensor: DispatchKindConversion<Autodiff<Flex, C>>,
{
    let ad: Vec<AdPrim> = inputs.into_iter().map(to_autodiff::<C>).collect();
    // The graph's arity is a compile-time constant: one arm per number of layers (1–10 in
    // all, e.g. an actor and a critic of up to 4 hidden layers each).
    let out = match ad.len() {
        3 => record::<C, 3>(ad, op),
        5 => record::<C, 5>(ad, op),
        7 => record::<C, 7>(ad, op),
        9 => record::<C, 9>(ad, op),
        11 => record::<C, 11>(ad, op),
        13 => record::<C, 13>(ad, op),
        15 => record::<C, 15>(ad, op),
        17 => record::<C, 17>(ad, op),
        19 => record::<C, 19>(ad, op),
        21 => record::<C, 21>(ad, op),
        n => panic!("fused MLP: {} layers in all (at most 10)", (n - 1) / 2),
    };
    Tensor::from_primitive::<Autodiff<Flex, C>>(out)
}

fn record<C: CheckpointStrategy, const N: usize>(inputs: Vec<AdPrim>, op: MlpBackward) -> AdPrim {
    let (prims, guards): (Vec<FlexTensor>, Vec<NodeGuard>) = inputs
        .into_iter()
        .map(|t| {
            let (p, g) = t.into_parts();
            (contiguous(p), g)
        })
        .unzip();
    let guards: [NodeGuard; N] = guards.try_into().expect("the arity matches N");
    // `prepare` takes the backward step; the forward pass runs on a copy of its description.
    let nets = op.clone();
    match <MlpBackward as Backward<Flex, N>>::prepare::<C>(op, guards)
        .compute_bound()
        .stateful()
    {
        OpsKind::Tracked(prep) => {
            let (out, hidden) = nets.forward_host(&prims, true);
            prep.finish(MlpState { prims, hidden }, out)
        }
        OpsKind::UnTracked(prep) => prep.finish(nets.forward_host(&prims, false).0),
    }
}

/// The networks of one fused operation (their activation and depths), and its backward step.
#[derive(Clone, Debug)]
struct MlpBackward {
    activation: Activation,
    depths: Vec<usize>,
}

/// What the backward pass needs: the inputs `[x, W₀, b₀, …]` (reference-counted, not copied)
/// and each network's hidden layers' activated outputs.
#[derive(Clone, Debug)]
struct MlpState {
    prims: Vec<FlexTensor>,
    hidden: Vec<Vec<Vec<f32>>>,
}

/// One network's gradients: (input index, gradient) of its tracked parameters, and its part
/// of ∂L/∂x when x is tracked.
type NetGradients = (Vec<(usize, FlexTensor)>, Option<Vec<f32>>);

impl MlpBackward {
    /// Index in the inputs of network `net`'s first weight.
    fn first_input(&self, net: usize) -> usize {
        1 + 2 * self.depths[..net].iter().sum::<usize>()
    }

    /// Runs `f` for every network of a batch of `batch` rows, results in the networks' order:
    /// the networks split over two threads when there are several and either the update's
    /// [`helper`] is spinning or the batch is at least [`PARALLEL_BATCH`] (then on rayon's).
    /// `f` learns whether they did, as its matrix multiplies should then keep to their thread.
    fn each_net<T: Send>(&self, batch: usize, f: impl Fn(usize, bool) -> T + Sync) -> Vec<T> {
        let n = self.depths.len();
        if n > 1 && (helper::active() || batch >= PARALLEL_BATCH) {
            let half = n / 2;
            let run = |nets: std::ops::Range<usize>| nets.map(|net| f(net, true)).collect();
            let (mut first, second): (Vec<T>, Vec<T>) =
                helper::join(|| run(0..half), || run(half..n));
            first.extend(second);
            first
        } else {
            (0..n).map(|net| f(net, false)).collect()
        }
    }

    /// The forward pass on host buffers, the outputs side by side; with `keep`, also the
    /// hidden activations for backward.
    fn forward_host(&self, p: &[FlexTensor], keep: bool) -> (FlexTensor, Vec<Vec<Vec<f32>>>) {
        let [batch, inputs] = p[0].layout().shape().dims::<2>();
        let x = f32s(&p[0]);
        let runs = self.each_net(batch, |net, parallel| {
            let first = self.first_input(net);
            let (mut width, mut hidden) = (inputs, Vec::new());
            let mut current: Option<Vec<f32>> = None; // None: the input is x, not copied
            for l in 0..self.depths[net] {
                let (w, b) = (&p[first + 2 * l], &p[first + 2 * l + 1]);
                let [n_in, n_out] = w.layout().shape().dims::<2>();
                assert_eq!(
                    n_in, width,
                    "fused MLP: a layer takes {n_in} inputs, given {width}"
                );
                let input = current.as_deref().unwrap_or(x);
                let mut z = f32s(b).repeat(batch);
                gemm(
                    [batch, n_in, n_out],
                    (input, n_in, 1),
                    (f32s(w), n_out, 1),
                    1.0,
                    &mut z,
                    parallel,
                );
                if l + 1 < self.depths[net] {
                    self.activation.forward_slice(&mut z);
                }
                if let Some(previous) = current.replace(z)
                    && keep
                {
                    hidden.push(previous);
                }
                width = n_out;
            }
            (current.expect("at least one layer"), width, hidden)
        });
        let total: usize = runs.iter().map(|r| r.1).sum();
        let (mut outputs, mut hidden) = (Vec::new(), Vec::new());
        for (values, width, h) in runs {
            outputs.push((values, width));
            hidden.push(h);
        }
        // One network's output is the result as it is; several are interleaved row by row.
        let out = if outputs.len() == 1 {
            outputs.pop().expect("one network").0
        } else {
            let mut out = Vec::with_capacity(batch * total);
            for row in 0..batch {
                for (values, width) in &outputs {
                    out.extend_from_slice(&values[row * width..(row + 1) * width]);
                }
            }
            out
        };
        (flex(out, [batch, total]), hidden)
    }

    /// Network `net`'s backward pass from ∂L/∂output `g` `[batch, outputs]`.
    fn net_backward(
        &self,
        net: usize,
        prims: &[FlexTensor],
        hidden: &[Vec<f32>],
        tracked: &[bool],
        mut g: Vec<f32>,
        parallel: bool,
    ) -> NetGradients {
        let [batch, _] = prims[0].layout().shape().dims::<2>();
        let first = self.first_input(net);
        let mut out = Vec::new();
        for l in (0..self.depths[net]).rev() {
            let (iw, ib) = (first + 2 * l, first + 2 * l + 1);
            let [n_in, n_out] = prims[iw].layout().shape().dims::<2>();
            let input = if l == 0 {
                f32s(&prims[0])
            } else {
                &hidden[l - 1][..]
            };
            if tracked[iw] {
                // ∂L/∂W = inputᵀ g
                let mut dw = vec![0.0; n_in * n_out];
                gemm(
                    [n_in, batch, n_out],
                    (input, 1, n_in),
                    (&g, n_out, 1),
                    0.0,
                    &mut dw,
                    parallel,
                );
                out.push((iw, flex(dw, [n_in, n_out])));
            }
            if tracked[ib] {
                let mut db = vec![0.0; n_out];
                for row in g.chunks_exact(n_out) {
                    db.iter_mut().zip(row).for_each(|(d, v)| *d += v);
                }
                out.push((ib, flex(db, [n_out])));
            }
            // Below the lowest tracked input no gradient is needed.
            if !tracked[0] && !tracked[first..iw].iter().any(|&t| t) {
                return (out, None);
            }
            // ∂L/∂input = g Wᵀ
            let mut gi = vec![0.0; batch * n_in];
            let w = f32s(&prims[iw]);
            gemm(
                [batch, n_out, n_in],
                (&g, n_out, 1),
                (w, 1, n_out),
                0.0,
                &mut gi,
                parallel,
            );
            if l == 0 {
                return (out, Some(gi));
            }
            self.activation.backward(&mut gi, &hidden[l - 1]);
            g = gi;
        }
        (out, None)
    }
}

impl<const N: usize> Backward<Flex, N> for MlpBackward {
    type State = MlpState;

    fn backward(self, ops: Ops<MlpState, N>, grads: &mut Gradients, _: &mut Checkpointer) {
        let Ops {
            parents,
            node,
            state: MlpState { prims, hidden },
        } = ops;
        let grad = contiguous(grads.consume::<Flex>(&node));
        let [batch, total] = grad.layout().shape().dims::<2>();
        let grad = f32s(&grad);
        let tracked: Vec<bool> = parents.iter().map(Option::is_some).collect();
        let widths: Vec<usize> = (0..self.depths.len())
            .map(|net| {
                let last = self.first_input(net) + 2 * (self.depths[net] - 1);
                prims[last].layout().shape()[1]
            })
            .collect();
        let results = self.each_net(batch, |net, parallel| {
            let (offset, width) = (widths[..net].iter().sum::<usize>(), widths[net]);
            let g = if width == total {
                grad.to_vec()
            } else {
                (0..batch)
                    .flat_map(|row| &grad[row * total + offset..row * total + offset + width])
                    .copied()
                    .collect()
            };
            self.net_backward(net, &prims, &hidden[net], &tracked, g, parallel)
        });
        let mut dx: Option<Vec<f32>> = None;
        for (params, net_dx) in results {
            for (index, gradient) in params {
                let parent = parents[index].as_ref().expect("a tracked input");
                grads.register::<Flex>(parent.id, gradient);
            }
            if let Some(part) = net_dx {
                match &mut dx {
                    None => dx = Some(part),
                    Some(sum) => sum.iter_mut().zip(part).for_each(|(s, v)| *s += v),
                }
            }
        }
        if let (Some(dx), Some(parent)) = (dx, &parents[0]) {
            let inputs = prims[0].layout().shape()[1];
            grads.register::<Flex>(parent.id, flex(dx, [batch, inputs]));
        }
    }
}

impl Activation {
    /// Applies the activation in place.
    fn forward_slice(self, z: &mut [f32]) {
        match self {
            Activation::Tanh => z.iter_mut().for_each(|v| *v = fast_tanh(*v)),
            Activation::Relu => z.iter_mut().for_each(|v| *v = v.max(0.0)),
        }
    }

    /// Turns ∂L/∂h into ∂L/∂z in place, from the activated outputs `h`.
    fn backward(self, g: &mut [f32], h: &[f32]) {
        match self {
            Activation::Tanh => g.iter_mut().zip(h).for_each(|(d, h)| *d *= 1.0 - h * h),
            Activation::Relu => g
                .iter_mut()
                .zip(h)
                .for_each(|(d, h)| *d = if *h > 0.0 { *d } else { 0.0 }),
        }
    }
}

/// tanh as a rational function of degree 13/6 on [−7.905, 7.905] (±1 beyond, where
/// single-precision tanh is 1 to the last bit): branch-free, so the loop over a layer vectorises,
/// and within 5 × 10⁻⁷ of `f32::tanh` (test), where libm's scalar tanhf took 10 ns an element.
#[inline]
fn fast_tanh(x: f32) -> f32 {
    const A: [f32; 7] = [
        4.893_524_6e-3,
        6.372_619_3e-4,
        1.485_722_4e-5,
        5.122_297e-8,
        -8.604_672e-11,
        2.000_188e-13,
        -2.760_768_5e-16,
    ];
    const B: [f32; 4] = [4.893_525e-3, 2.268_434_7e-3, 1.185_347_1e-4, 1.198_258_4e-6];
    let x = x.clamp(-7.905_311, 7.905_311);
    let x2 = x * x;
    // Horner's scheme with separate multiplies and adds: `mul_add` is a libm call unless the
    // build targets FMA, and the call keeps the loop from vectorising.
    let p = A[6] * x2 + A[5];
    let p = p * x2 + A[4];
    let p = p * x2 + A[3];
    let p = p * x2 + A[2];
    let p = p * x2 + A[1];
    let p = x * (p * x2 + A[0]);
    let q = B[3] * x2 + B[2];
    let q = q * x2 + B[1];
    let q = q * x2 + B[0];
    p / q
}

/// `c[m×n] = β·c + a[m×k]·b[k×n]`, row-major `c`, `a` and `b` given as (slice, row stride,
/// column stride). The `gemm` crate is burn-flex's own matrix multiply: runtime-selected SIMD
/// kernels, no packing of operands as small as these, and above its size threshold the rows
/// and columns of `c` split over rayon's threads unless the networks already run `parallel`
/// (each element still sums in one order, so the result does not depend on the thread count).
fn gemm(
    [m, k, n]: [usize; 3],
    a: (&[f32], usize, usize),
    b: (&[f32], usize, usize),
    beta: f32,
    c: &mut [f32],
    parallel: bool,
) {
    let extent = |(s, rs, cs): (&[f32], usize, usize), rows: usize, cols: usize| {
        rows == 0 || cols == 0 || (rows - 1) * rs + (cols - 1) * cs < s.len()
    };
    assert!(extent(a, m, k) && extent(b, k, n) && c.len() == m * n);
    // SAFETY: the asserts keep every element the strides address inside the slices; with
    // β = 0 `c` is only written.
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            c.as_mut_ptr(),
            1,
            n as isize,
            beta != 0.0,
            a.0.as_ptr(),
            a.2 as isize,
            a.1 as isize,
            b.0.as_ptr(),
            b.2 as isize,
            b.1 as isize,
            beta,
            1.0,
            false,
            false,
            false,
            if parallel {
                gemm::Parallelism::None
            } else {
                gemm::Parallelism::Rayon(0)
            },
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::activation::relu;
    use burn::tensor::{Device, TensorData};
    use rand::{Rng, RngExt, SeedableRng};

    fn random(rng: &mut impl Rng, n: usize, scale: f32) -> Vec<f32> {
        (0..n)
            .map(|_| (rng.random::<f32>() * 2.0 - 1.0) * scale)
            .collect()
    }

    #[test]
    fn fast_tanh_is_within_5e_7_of_libm() {
        let worst = (-1_000_000..=1_000_000)
            .map(|i| i as f32 * 1e-5)
            .chain([-30.0, -8.0, 8.0, 30.0, f32::MAX, f32::MIN])
            .map(|x| (fast_tanh(x) - x.tanh()).abs())
            .fold(0.0f32, f32::max);
        assert!(worst < 5e-7, "worst error {worst}");
    }

    /// The fused MLP against the same network of burn operations: outputs and the gradients
    /// of every weight, bias and the input under a random cotangent agree to 1e-5.
    fn agrees_with_composed(activation: Activation, x_tracked: bool) {
        let device = Device::flex().autodiff();
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(3);
        let (batch, sizes) = (37, [11, 16, 9, 4]);
        let tensor2 =
            |v: Vec<f32>, s: [usize; 2]| Tensor::<2>::from_data(TensorData::new(v, s), &device);
        let layers: Vec<(Tensor<2>, Tensor<1>)> = sizes
            .windows(2)
            .map(|w| {
                let weight = tensor2(random(&mut rng, w[0] * w[1], 0.6), [w[0], w[1]]);
                let bias = Tensor::<1>::from_data(
                    TensorData::new(random(&mut rng, w[1], 0.3), [w[1]]),
                    &device,
                );
                (weight.require_grad(), bias.require_grad())
            })
            .collect();
        let x = tensor2(random(&mut rng, batch * sizes[0], 2.0), [batch, sizes[0]]);
        let x = if x_tracked { x.require_grad() } else { x };
        let cotangent = tensor2(random(&mut rng, batch * 4, 1.0), [batch, 4]);

        let fused = forward(x.clone(), &[&layers], activation);
        let mut h = x.clone();
        for (i, (w, b)) in layers.iter().enumerate() {
            h = h.matmul(w.clone()) + b.clone().unsqueeze_dim(0);
            if i + 1 < layers.len() {
                h = match activation {
                    Activation::Tanh => h.tanh(),
                    Activation::Relu => relu(h),
                };
            }
        }
        let close = |a: Vec<f32>, b: Vec<f32>, what: &str| {
            assert_eq!(a.len(), b.len());
            for (i, (a, b)) in a.iter().zip(&b).enumerate() {
                assert!(
                    (a - b).abs() <= 1e-5 * (1.0 + b.abs()),
                    "{what}[{i}]: {a} vs {b}"
                );
            }
        };
        close(
            crate::distribution::to_vec(&fused),
            crate::distribution::to_vec(&h),
            "output",
        );
        let fused_grads = (fused * cotangent.clone()).sum().backward();
        let composed_grads = (h * cotangent).sum().backward();
        for (i, (w, b)) in layers.iter().enumerate() {
            let grad = |t: &Tensor<2>, g| crate::distribution::to_vec(&t.grad(g).expect("tracked"));
            close(
                grad(w, &fused_grads),
                grad(w, &composed_grads),
                &format!("dW{i}"),
            );
            let grad1 =
                |t: &Tensor<1>, g| crate::distribution::to_vec(&t.grad(g).expect("tracked"));
            close(
                grad1(b, &fused_grads),
                grad1(b, &composed_grads),
                &format!("db{i}"),
            );
        }
        match x_tracked {
            true => {
                let grad = |g| crate::distribution::to_vec(&x.grad(g).expect("tracked"));
                close(grad(&fused_grads), grad(&composed_grads), "dx");
            }
            false => assert!(x.grad(&fused_grads).is_none()),
        }
    }

    #[test]
    fn tanh_mlp_matches_burn_operations_and_their_gradients() {
        agrees_with_composed(Activation::Tanh, false);
        agrees_with_composed(Activation::Tanh, true);
    }

    #[test]
    fn relu_mlp_matches_burn_operations_and_their_gradients() {
        agrees_with_composed(Activation::Relu, true);
    }

    #[test]
    fn the_inference_device_computes_the_same_output_without_a_graph() {
        let device = Device::flex();
        let w = Tensor::<2>::from_data(TensorData::new(vec![1.0, -2.0, 0.5, 3.0], [2, 2]), &device);
        let b = Tensor::<1>::from_data(TensorData::new(vec![0.1, -0.1], [2]), &device);
        let w2 = Tensor::<2>::from_data(TensorData::new(vec![2.0, -1.0], [2, 1]), &device);
        let b2 = Tensor::<1>::from_data(TensorData::new(vec![0.5], [1]), &device);
        let x = Tensor::<2>::from_data(TensorData::new(vec![0.3, -0.7], [1, 2]), &device);
        let out =
            crate::distribution::to_vec(&forward(x, &[&[(w, b), (w2, b2)]], Activation::Tanh));
        let h = [
            (0.3f32 * 1.0 - 0.7 * 0.5 + 0.1).tanh(),
            (0.3f32 * -2.0 - 0.7 * 3.0 - 0.1).tanh(),
        ];
        let expected = 2.0 * h[0] - h[1] + 0.5;
        assert!((out[0] - expected).abs() < 1e-6, "{} vs {expected}", out[0]);
    }

    /// Two networks in one operation, one after the other (23 rows) and in parallel (300),
    /// give each network's own output side by side, the gradients each gives alone, and ∂L/∂x
    /// as the sum of both.
    #[test]
    fn two_networks_in_one_operation_match_each_alone() {
        for batch in [23, 300] {
            assert_eq!(batch >= PARALLEL_BATCH, batch == 300);
            two_networks_match_each_alone(batch);
        }
        // On the update's helper thread, at any batch (bit for bit: which thread runs a
        // network does not change its arithmetic).
        helper::during(|| two_networks_match_each_alone(23));
    }

    fn two_networks_match_each_alone(batch: usize) {
        let device = Device::flex().autodiff();
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(5);
        let mut net = |sizes: &[usize]| -> Vec<(Tensor<2>, Tensor<1>)> {
            sizes
                .windows(2)
                .map(|w| {
                    let weight = TensorData::new(random(&mut rng, w[0] * w[1], 0.5), [w[0], w[1]]);
                    let bias = TensorData::new(random(&mut rng, w[1], 0.2), [w[1]]);
                    (
                        Tensor::<2>::from_data(weight, &device).require_grad(),
                        Tensor::<1>::from_data(bias, &device).require_grad(),
                    )
                })
                .collect()
        };
        let (actor, critic) = (net(&[7, 12, 12, 4]), net(&[7, 9, 1]));
        let x = Tensor::<2>::from_data(
            TensorData::new(random(&mut rng, batch * 7, 1.5), [batch, 7]),
            &device,
        )
        .require_grad();
        let cotangent = TensorData::new(random(&mut rng, batch * 5, 1.0), [batch, 5]);
        let cotangent = Tensor::<2>::from_data(cotangent, &device);
        let both = forward(x.clone(), &[&actor, &critic], Activation::Tanh);
        let a = forward(x.clone(), &[&actor], Activation::Tanh);
        let c = forward(x.clone(), &[&critic], Activation::Tanh);
        use crate::distribution::to_vec as v;
        assert_eq!(v(&both), v(&Tensor::cat(vec![a.clone(), c.clone()], 1)));
        let joint = (both * cotangent.clone()).sum().backward();
        let alone =
            (a * cotangent.clone().narrow(1, 0, 4)).sum() + (c * cotangent.narrow(1, 4, 1)).sum();
        let alone = alone.backward();
        for (w, b) in actor.iter().chain(&critic) {
            assert_eq!(v(&w.grad(&joint).unwrap()), v(&w.grad(&alone).unwrap()));
            assert_eq!(v(&b.grad(&joint).unwrap()), v(&b.grad(&alone).unwrap()));
        }
        let (dx, want) = (v(&x.grad(&joint).unwrap()), v(&x.grad(&alone).unwrap()));
        for (d, w) in dx.iter().zip(&want) {
            assert!((d - w).abs() <= 1e-6 * (1.0 + w.abs()), "{d} vs {w}");
        }
    }
}
