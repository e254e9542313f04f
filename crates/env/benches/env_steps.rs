//! Environment steps per second: `Footstep2d` without and with obstacles (and with the route
//! observation, which plans a global path at each reset and replan), one environment and
//! a `VecEnv` of 64 on 1 and 2 threads; `Footstep3d` (default physics), one environment and a
//! `VecEnv` of 8 and 16 on 2 threads. Run with `cargo bench -p env`; criterion reports
//! throughput in steps per second ("elem/s").

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use env::{Env, Footstep2d, Footstep2dConfig, Footstep3d, Footstep3dConfig, VecEnv};
use rand::{RngExt, SeedableRng};
use std::hint::black_box;

const VEC_ENVS: usize = 64;

/// A fixed table of random actions in [−1, 1], cycled through.
fn action_table(len: usize) -> Vec<f32> {
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(0);
    (0..len).map(|_| rng.random_range(-1.0..1.0)).collect()
}

fn single(c: &mut Criterion) {
    let mut group = c.benchmark_group("footstep2d/single");
    group.throughput(Throughput::Elements(1));
    for (name, obstacles, route) in [
        ("open", false, false),
        ("obstacles", true, false),
        ("obstacles-route", true, true),
    ] {
        let mut config = Footstep2dConfig::new(obstacles, false);
        config.task.route = route.then(env::RouteOptions::default);
        let mut env = Footstep2d::new(config);
        let mut obs = vec![0.0; env.spec().observation.dim()];
        env.reset(Some(1), &mut obs).unwrap();
        let actions = action_table(6 * 1024);
        let mut k = 0;
        group.bench_function(name, |b| {
            b.iter(|| {
                let t = env.step(black_box(&actions[k..k + 6]), &mut obs).unwrap();
                k = (k + 6) % actions.len();
                if t.done() {
                    env.reset(None, &mut obs).unwrap();
                }
                black_box(t.reward)
            })
        });
    }
    group.finish();
}

fn vectorised(c: &mut Criterion) {
    let mut group = c.benchmark_group("footstep2d/vec64");
    group.throughput(Throughput::Elements(VEC_ENVS as u64));
    for obstacles in [false, true] {
        for threads in [1, 2] {
            let envs = (0..VEC_ENVS)
                .map(|_| Footstep2d::new(Footstep2dConfig::new(obstacles, false)))
                .collect();
            let mut venv = VecEnv::new(envs, 1).unwrap().with_threads(threads).unwrap();
            let actions = action_table(6 * VEC_ENVS * 16);
            let mut k = 0;
            let stride = 6 * VEC_ENVS;
            let name = format!(
                "{}/{threads}-threads",
                if obstacles { "obstacles" } else { "open" }
            );
            group.bench_function(name, |b| {
                b.iter(|| {
                    venv.step(black_box(&actions[k..k + stride])).unwrap();
                    k = (k + stride) % actions.len();
                })
            });
        }
    }
    group.finish();
}

/// Footstep3d double steps of random actions: one environment, then VecEnvs on 2 threads.
fn footstep3d(c: &mut Criterion) {
    let mut group = c.benchmark_group("footstep3d");
    group.sample_size(10);
    let make = || Footstep3d::new(Footstep3dConfig::new(false, false)).unwrap();
    let actions = action_table(6 * 16 * 16);
    let mut env = make();
    let mut obs = vec![0.0; env.spec().observation.dim()];
    env.reset(Some(1), &mut obs).unwrap();
    let mut k = 0;
    group.throughput(Throughput::Elements(1));
    group.bench_function("single", |b| {
        b.iter(|| {
            let t = env.step(black_box(&actions[k..k + 6]), &mut obs).unwrap();
            k = (k + 6) % actions.len();
            if t.done() {
                env.reset(None, &mut obs).unwrap();
            }
        })
    });
    for n in [8, 16] {
        let mut venv = VecEnv::new((0..n).map(|_| make()).collect(), 1)
            .unwrap()
            .with_threads(2)
            .unwrap();
        let stride = 6 * n;
        let mut k = 0;
        group.throughput(Throughput::Elements(n as u64));
        group.bench_function(format!("vec{n}/2-threads"), |b| {
            b.iter(|| {
                venv.step(black_box(&actions[k..k + stride])).unwrap();
                k = (k + stride) % actions.len();
            })
        });
    }
    group.finish();
}

criterion_group!(benches, single, vectorised, footstep3d);
criterion_main!(benches);
