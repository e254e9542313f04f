//! The PPO update's cost: one minibatch step (forward, loss, backward, gradient clipping,
//! Adam) for the Beta and the Gaussian head at minibatch 64 and 512, and one iteration of
//! stable-baselines3's default PPO on footstep2d (8 envs × 256 steps collected, then 10 epochs
//! of minibatch 64, 2×64 tanh, Gaussian head), whose throughput compares with SB3's 2 077
//! steps/s measured on this machine (issue 19). Run with
//! `cargo bench --profile dev -p ppo --bench update` (the dev profile optimises burn and ppo
//! fully and reuses the test build; `bench` would build everything again for release);
//! criterion reports samples (minibatch) or environment steps (iteration) per second as
//! "elem/s".

use burn::tensor::{Device, Tensor, TensorData};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use env::{Footstep2d, Footstep2dConfig};
use ppo::host_ops::{helper, mlp};
use ppo::policy::Activation;
use ppo::{DistributionKind, PpoConfig, Trainer};
use std::hint::black_box;

/// The cli's allocator, so that the benchmark measures what `cli train` runs.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn trainer(config: PpoConfig) -> Trainer<Footstep2d> {
    let envs = (0..config.n_envs)
        .map(|_| Footstep2d::new(Footstep2dConfig::new(false, false)))
        .collect();
    let mut trainer = Trainer::new(config, envs, 0).unwrap();
    trainer.collect_rollout().unwrap();
    trainer
}

fn minibatch_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("ppo/minibatch_step");
    for distribution in [DistributionKind::Beta, DistributionKind::Gaussian] {
        for batch in [64, 512] {
            // One epoch over a buffer of exactly one minibatch: `update` takes one step.
            let mut t = trainer(PpoConfig {
                n_envs: 8,
                n_steps: batch / 8,
                batch_size: batch,
                n_epochs: 1,
                distribution,
                ..PpoConfig::default()
            });
            group.throughput(Throughput::Elements(batch as u64));
            let name = format!("{}/{batch}", distribution.name());
            group.bench_function(name, |b| b.iter(|| black_box(t.update().unwrap().loss)));
        }
    }
    group.finish();
}

/// The actor's and critic's passes alone (SB3's 2×64 tanh networks on footstep2d's 17 inputs,
/// 2 and 1 outputs), forward and backward: with the update's helper thread, and without it
/// (one after the other below 256 rows, on rayon's threads from 256 rows on).
fn networks(c: &mut Criterion) {
    let mut group = c.benchmark_group("ppo/networks");
    let device = Device::flex().autodiff();
    let param = |rows: usize, cols: usize| {
        let values = (0..rows * cols).map(|i| ((i * 7919) % 101) as f32 / 500.0 - 0.1);
        let weight = TensorData::new(values.collect(), [rows, cols]);
        let bias = TensorData::new(vec![0.01; cols], [cols]);
        (
            Tensor::<2>::from_data(weight, &device).require_grad(),
            Tensor::<1>::from_data(bias, &device).require_grad(),
        )
    };
    let actor = vec![param(17, 64), param(64, 64), param(64, 2)];
    let critic = vec![param(17, 64), param(64, 64), param(64, 1)];
    for batch in [64, 512] {
        let x =
            Tensor::<2>::from_data(TensorData::new(vec![0.3; batch * 17], [batch, 17]), &device);
        let pass = || {
            let out = mlp::forward(x.clone(), &[&actor, &critic], Activation::Tanh);
            black_box(out.sum().backward())
        };
        group.throughput(Throughput::Elements(batch as u64));
        group.bench_function(format!("without_helper/{batch}"), |b| b.iter(pass));
        helper::during(|| {
            group.bench_function(format!("helper/{batch}"), |b| b.iter(pass));
        });
    }
    group.finish();
}

fn sb3_default_iteration(c: &mut Criterion) {
    let mut group = c.benchmark_group("ppo/sb3_default");
    group.sample_size(10);
    let config = ppo::bench::sb3_default();
    group.throughput(Throughput::Elements(
        (config.n_envs * config.n_steps) as u64,
    ));
    let mut t = trainer(config);
    group.bench_function("iteration", |b| {
        b.iter(|| {
            t.collect_rollout().unwrap();
            black_box(t.update().unwrap().loss)
        })
    });
    group.finish();
}

criterion_group!(benches, minibatch_step, networks, sb3_default_iteration);
criterion_main!(benches);
