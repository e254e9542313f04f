//! ln Γ and ψ (digamma) as compositions of elementary tensor operations.
//!
//! burn 0.22 has neither, so they are built from the shifted Stirling series: for x > 0 and
//! z = x + 6, ln Γ(x) = ln Γ(z) − ln(x(x+1)…(x+5)) and ψ(x) = ψ(z) − Σ_{i<6} 1/(x+i), with the
//! asymptotic series at z ≥ 6 accurate to f32 precision. Because they are ordinary tensor
//! expressions, autodiff differentiates them exactly: d/dx ln Γ is the composed ψ's series,
//! and the entropy's gradient (which needs ψ′) comes for free. They serve the backends other
//! than Flex; on Flex the Beta head runs on the host ([`crate::host_ops::beta`]).

use burn::tensor::Tensor;

const SHIFT: usize = 6;
const HALF_LN_TWO_PI: f64 = 0.918_938_533_204_672_8;

/// ln Γ(x), elementwise, for x > 0.
pub fn lgamma<const D: usize>(x: Tensor<D>) -> Tensor<D> {
    let mut product = x.clone();
    for i in 1..SHIFT {
        product = product * x.clone().add_scalar(i as f64);
    }
    let z = x.add_scalar(SHIFT as f64);
    let inv = z.clone().recip();
    let inv2 = inv.clone().square();
    // 1/(12z) − 1/(360z³) + 1/(1260z⁵)
    let series = inv.clone()
        * (inv2.clone() * (inv2.mul_scalar(1.0 / 1260.0).sub_scalar(1.0 / 360.0)))
            .add_scalar(1.0 / 12.0);
    let stirling =
        (z.clone().sub_scalar(0.5) * z.clone().log()) - z + series.add_scalar(HALF_LN_TWO_PI);
    stirling - product.log()
}

/// ψ(x) = d/dx ln Γ(x), elementwise, for x > 0.
pub fn digamma<const D: usize>(x: Tensor<D>) -> Tensor<D> {
    let mut reciprocal_sum = x.clone().recip();
    for i in 1..SHIFT {
        reciprocal_sum = reciprocal_sum + x.clone().add_scalar(i as f64).recip();
    }
    let z = x.add_scalar(SHIFT as f64);
    let inv = z.clone().recip();
    let inv2 = inv.clone().square();
    // ln z − 1/(2z) − 1/(12z²) + 1/(120z⁴) − 1/(252z⁶)
    let series = inv2.clone()
        * (inv2.clone() * (inv2.mul_scalar(-1.0 / 252.0).add_scalar(1.0 / 120.0)))
            .sub_scalar(1.0 / 12.0);
    z.log() - inv.mul_scalar(0.5) + series - reciprocal_sum
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::{Device, TensorData};

    fn device() -> Device {
        Device::flex()
    }

    fn eval(f: fn(Tensor<1>) -> Tensor<1>, xs: &[f32]) -> Vec<f32> {
        let t = Tensor::<1>::from_data(TensorData::new(xs.to_vec(), [xs.len()]), &device());
        f(t).into_data().try_to_vec::<f32>().unwrap()
    }

    /// Known values: Γ(1) = Γ(2) = 1, Γ(½) = √π, Γ(10) = 9!, Γ(3.5) = 15√π/8; large and small x.
    #[test]
    fn lgamma_matches_known_values() {
        let pi = std::f64::consts::PI;
        let cases = [
            (1.0, 0.0),
            (2.0, 0.0),
            (0.5, 0.5 * pi.ln()),
            (10.0, 362_880f64.ln()),
            (3.5, (15.0 * pi.sqrt() / 8.0).ln()),
            (0.01, 4.599_479_878_042_022),
            (100.0, 359.134_205_369_575_4),
        ];
        let got = eval(lgamma, &cases.map(|c| c.0 as f32));
        for ((x, want), g) in cases.iter().zip(got) {
            let tol = 2e-6 * want.abs().max(1.0);
            assert!(
                (f64::from(g) - want).abs() < tol,
                "lgamma({x}) = {g}, want {want}"
            );
        }
    }

    /// ψ(1) = −γ, ψ(½) = −γ − 2 ln 2, ψ(x+1) = ψ(x) + 1/x, ψ(100) from tables.
    #[test]
    fn digamma_matches_known_values_and_the_recurrence() {
        let gamma = 0.577_215_664_901_532_9;
        let cases = [
            (1.0, -gamma),
            (0.5, -gamma - 2.0 * 2f64.ln()),
            (2.0, 1.0 - gamma),
            (100.0, 4.600_161_852_738_087),
        ];
        let got = eval(digamma, &cases.map(|c| c.0 as f32));
        for ((x, want), g) in cases.iter().zip(got) {
            assert!(
                (f64::from(g) - want).abs() < 2e-6,
                "digamma({x}) = {g}, want {want}"
            );
        }
        let xs = [0.3f32, 1.7, 4.2, 25.0];
        let a = eval(digamma, &xs);
        let b = eval(digamma, &xs.map(|x| x + 1.0));
        for ((x, a), b) in xs.iter().zip(a).zip(b) {
            assert!((b - a - 1.0 / x).abs() < 2e-6, "recurrence at {x}");
        }
    }

    /// Autodiff through the composed ln Γ gives ψ, and through ψ gives the trigamma function's
    /// reference values (Σₖ 1/(x+k)², summed in f64 with the asymptotic tail).
    #[test]
    fn gradients_are_exact_through_autodiff() {
        let ad = device().autodiff();
        let xs = vec![0.4f32, 1.0, 2.5, 7.0, 40.0];
        let x = Tensor::<1>::from_data(TensorData::new(xs.clone(), [xs.len()]), &ad).require_grad();
        let grads = lgamma(x.clone()).sum().backward();
        let dlgamma = x
            .grad(&grads)
            .unwrap()
            .into_data()
            .try_to_vec::<f32>()
            .unwrap();
        let psi = eval(digamma, &xs);
        for ((x, g), p) in xs.iter().zip(&dlgamma).zip(&psi) {
            assert!(
                (g - p).abs() < 1e-5 * p.abs().max(1.0),
                "d lgamma({x}) = {g}, digamma = {p}"
            );
        }
        let x = Tensor::<1>::from_data(TensorData::new(xs.clone(), [xs.len()]), &ad).require_grad();
        let grads = digamma(x.clone()).sum().backward();
        let trigamma = x
            .grad(&grads)
            .unwrap()
            .into_data()
            .try_to_vec::<f32>()
            .unwrap();
        let reference = [
            7.275_356_590_529_638,
            1.644_934_066_848_241_3, // π²/6
            0.490_357_756_100_228,
            0.153_545_177_959_341_08,
            0.025_315_103_841_290_91,
        ];
        for ((x, g), want) in xs.iter().zip(trigamma).zip(reference) {
            assert!(
                (f64::from(g) - want).abs() < 1e-4 * want.max(1.0),
                "trigamma({x}) = {g}, reference {want}"
            );
        }
    }
}
