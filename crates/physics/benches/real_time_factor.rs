//! Simulated seconds per wall second: one standing world, and 8 worlds on 2 rayon threads.
//!
//! `cargo bench -p physics --bench real_time_factor`. Each iteration simulates 0.5 s per world
//! (42 steps at the default 12 ms); criterion's throughput is in steps, so
//! "elem/s" × dt = simulated seconds per wall second. The 8-world case also reports the
//! real-time factor summed over all worlds.

use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use nalgebra::Vector2;
use physics::{ModelConfig, ModelVariant, Scene, StepOutcome, World, WorldConfig};
use rayon::prelude::*;

const SECONDS: f64 = 0.5;

fn standing_worlds(config: &WorldConfig, n: usize) -> Vec<World> {
    (0..n)
        .map(|i| {
            let mut w = World::new(config.clone()).expect("default config is valid");
            w.reset(Vector2::new(2.0 * i as f64, 0.0), 0.0, &Scene::default())
                .expect("valid start");
            w
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .expect("2-thread pool");
    for (name, variant) in [
        ("legs12", ModelVariant::Legs12),
        ("full20", ModelVariant::Full20),
    ] {
        let config = WorldConfig {
            model: ModelConfig {
                variant,
                extra_mass_kg: 0.0,
            },
            ..WorldConfig::default()
        };
        let steps = (SECONDS / config.dt).round() as u64;
        let mut group = c.benchmark_group(format!("physics_{name}"));
        group.sample_size(10);
        group.throughput(Throughput::Elements(steps));
        group.bench_function("1_world_standing", |b| {
            b.iter_batched(
                || standing_worlds(&config, 1),
                |mut worlds| assert_eq!(worlds[0].step_for(SECONDS), StepOutcome::Ok),
                BatchSize::LargeInput,
            )
        });
        group.throughput(Throughput::Elements(steps * 8));
        group.bench_function("8_worlds_2_threads", |b| {
            b.iter_batched(
                || standing_worlds(&config, 8),
                |mut worlds| {
                    pool.install(|| {
                        worlds
                            .par_iter_mut()
                            .for_each(|w| assert_eq!(w.step_for(SECONDS), StepOutcome::Ok))
                    })
                },
                BatchSize::LargeInput,
            )
        });
        group.finish();
        for (worlds, threads) in [(1, 1), (8, 2)] {
            let r = physics::bench::real_time_factor(&config, worlds, threads, 2.0)
                .expect("standing worlds do not blow up");
            println!(
                "physics {name}: {worlds} world(s) on {threads} thread(s): real-time factor {:.1} \
                 ({:.0} us per world step)",
                r.real_time_factor, r.micros_per_world_step
            );
        }
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
