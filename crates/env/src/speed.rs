//! Speed of environments: environment steps per second of one environment and of a
//! [`VecEnv`], on a fixed varied action sequence (the speed of a step does not depend on how
//! its action was drawn). `cli bench footstep3d` prints these.

use crate::api::{Env, EnvError};
use crate::config::EnvConfig;
use crate::vec_env::VecEnv;
use std::time::Instant;

/// A varied action sequence in [−1, 1]⁶ without a random generator.
pub fn action(step: usize, env: usize) -> [f32; 6] {
    std::array::from_fn(|i| ((step as f32) * 1.7 + (env * 6 + i) as f32 * 0.9).sin())
}

/// Steps per second of one environment built from `config` over `steps` steps (reset when an
/// episode ends).
pub fn single(config: &EnvConfig, steps: usize) -> Result<f64, EnvError> {
    let mut env = config.build()?;
    let mut obs = vec![0.0; env.spec().observation.dim()];
    env.reset(Some(0), &mut obs)?;
    let start = Instant::now();
    for k in 0..steps {
        if env.step(&action(k, 0), &mut obs)?.done() {
            env.reset(None, &mut obs)?;
        }
    }
    Ok(steps as f64 / start.elapsed().as_secs_f64())
}

/// Steps per second (all environments' steps together) of a `VecEnv` of `envs` environments
/// on `threads` threads, over at least `steps` steps. Refuses more than 1024 environments or
/// 256 threads, and zero of anything.
pub fn vectorised(
    config: &EnvConfig,
    envs: usize,
    threads: usize,
    steps: usize,
) -> Result<f64, EnvError> {
    if !(1..=1024).contains(&envs) || !(1..=256).contains(&threads) || steps == 0 {
        return Err(EnvError::Config(format!(
            "{envs} environments on {threads} threads for {steps} steps: from 1 to 1024 \
             environments on 1 to 256 threads, at least 1 step"
        )));
    }
    let mut vec_env = VecEnv::new(config.build_many(envs)?, 0)?
        .with_threads(threads)
        .map_err(|e| EnvError::Config(format!("{threads} threads: {e}")))?;
    let rounds = steps.div_ceil(envs);
    let mut actions = vec![0.0; envs * 6];
    let start = Instant::now();
    for k in 0..rounds {
        for (i, a) in actions.chunks_exact_mut(6).enumerate() {
            a.copy_from_slice(&action(k, i));
        }
        vec_env.step(&actions)?;
    }
    Ok((rounds * envs) as f64 / start.elapsed().as_secs_f64())
}
