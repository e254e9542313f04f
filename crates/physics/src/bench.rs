//! Real-time factor measurement, for `cli bench physics` and the criterion benchmark.

use std::time::Instant;

use nalgebra::Vector2;
use rayon::prelude::*;

use crate::PhysicsError;
use crate::world::{Scene, StepOutcome, World, WorldConfig};

/// How fast the simulation runs.
#[derive(Clone, Debug, PartialEq)]
pub struct RealTimeFactor {
    /// Number of worlds stepped.
    pub worlds: usize,
    /// Threads of the rayon pool that stepped them.
    pub threads: usize,
    /// Simulated seconds per world.
    pub simulated_seconds: f64,
    /// Wall-clock seconds of the stepping (world construction excluded).
    pub wall_seconds: f64,
    /// Total simulated seconds (all worlds) per wall-clock second.
    pub real_time_factor: f64,
    /// Wall-clock microseconds per step of one world, i.e. `wall / (steps · worlds)`.
    pub micros_per_world_step: f64,
}

impl RealTimeFactor {
    /// The markdown table header of [`RealTimeFactor::markdown_row`]; `period` is the
    /// environment step the last column converts to [s].
    pub fn markdown_header(period: f64) -> String {
        format!(
            "| worlds | threads | simulated s per wall s | µs per world step | env steps/s ({period:.3} s each) |\n|---|---|---|---|---|"
        )
    }

    /// One row: worlds, threads, real-time factor, µs per step, environment steps of `period`
    /// seconds per wall second.
    pub fn markdown_row(&self, period: f64) -> String {
        format!(
            "| {} | {} | {:.1} | {:.1} | {:.0} |",
            self.worlds,
            self.threads,
            self.real_time_factor,
            self.micros_per_world_step,
            self.real_time_factor / period
        )
    }
}

/// Builds `worlds` worlds with `config`, each with the robot standing (at x = 2·i m), and steps
/// them for `seconds` of simulated time on a rayon pool of `threads` threads (chunks of worlds
/// per thread). Errors on bad input or if any world blows up.
pub fn real_time_factor(
    config: &WorldConfig,
    worlds: usize,
    threads: usize,
    seconds: f64,
) -> Result<RealTimeFactor, PhysicsError> {
    let usable = (1..=1024).contains(&worlds)
        && (1..=256).contains(&threads)
        && seconds > 0.0
        && seconds <= 3600.0;
    if !usable {
        return Err(PhysicsError::Bench(format!(
            "worlds = {worlds}, threads = {threads}, seconds = {seconds}: from 1 to 1024 worlds \
             on 1 to 256 threads, seconds from above 0 to 3600"
        )));
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| PhysicsError::Bench(format!("thread pool of {threads}: {e}")))?;
    let mut all = (0..worlds)
        .map(|i| {
            let mut w = World::new(config.clone())?;
            w.reset(Vector2::new(2.0 * i as f64, 0.0), 0.0, &Scene::default())?;
            Ok(w)
        })
        .collect::<Result<Vec<_>, PhysicsError>>()?;
    let steps = (seconds / config.dt).round().max(1.0) as u64;
    let start = Instant::now();
    let outcomes: Vec<StepOutcome> = pool.install(|| {
        all.par_iter_mut()
            .map(|w| {
                for _ in 0..steps {
                    if let outcome @ StepOutcome::BlownUp(_) = w.step() {
                        return outcome;
                    }
                }
                StepOutcome::Ok
            })
            .collect()
    });
    let wall = start.elapsed().as_secs_f64();
    if let Some(StepOutcome::BlownUp(b)) = outcomes.into_iter().find(|o| *o != StepOutcome::Ok) {
        return Err(PhysicsError::Bench(format!(
            "a standing world blew up: {}: {}",
            b.body, b.reason
        )));
    }
    let simulated = steps as f64 * config.dt;
    Ok(RealTimeFactor {
        worlds,
        threads,
        simulated_seconds: simulated,
        wall_seconds: wall,
        real_time_factor: simulated * worlds as f64 / wall,
        micros_per_world_step: wall * 1e6 / (steps as f64 * worlds as f64),
    })
}
