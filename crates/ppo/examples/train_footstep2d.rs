//! Trains a footstep2d policy with the library alone — an evaluation callback that keeps the
//! best policy, a checkpoint callback — and evaluates it on a scenario set, as `cli train` and
//! `cli eval` do. `cargo run --release -p ppo --example train_footstep2d [STEPS] [DIR]`.

use env::evaluation::{Summary, run_set};
use env::footstep::task::EVALUATION_MAX_STEPS;
use env::{EnvConfig, EnvName, ScenarioSet};
use ppo::saved::Policy;
use ppo::{CheckpointCallback, EvalCallback, EvalSchedule, Evaluator, PpoConfig, RunDir, Trainer};
use std::time::Duration;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let steps: u64 = args.next().map_or(Ok(200_000), |s| s.parse())?;
    let run = RunDir::new(args.next().unwrap_or_else(|| "runs/example".into()));

    // The environment as a value, and the tuned hyperparameters for it (`cli train`'s).
    let env = EnvConfig::new(EnvName::Footstep2d, false, false);
    let config = PpoConfig {
        n_timesteps: steps,
        ..ppo::defaults::tuned(&env)
    };
    let mut trainer = Trainer::new(config.clone(), env.build_many(config.n_envs)?, 0)?;

    // Evaluate 50 episodes every 50 k steps, keeping the best policy; checkpoint every 30 s.
    let evaluator = Evaluator::new(move || env.build(), 50, 0);
    let mut eval = EvalCallback::new(evaluator, EvalSchedule::Every(50_000))
        .save_best(&run.best(), env)
        .on_result(|r| {
            println!(
                "{} steps: return {:.2}, success {:.2}",
                r.timesteps, r.mean_return, r.success_rate
            );
            Ok(ppo::Control::Continue)
        });
    let mut checkpoint = CheckpointCallback::new(&run.checkpoint(), env, Duration::from_secs(30));
    ppo::learn(&mut trainer, steps, &mut [&mut eval, &mut checkpoint])?;
    trainer.save_policy(&run.final_policy(), &env)?;

    // The final policy on 100 scenarios of the evaluation set, with the 100 s limit (spec §8).
    let set = ScenarioSet::generate(100, ScenarioSet::EVALUATION_SEED, false);
    let (mut policy, _) = Policy::load(&run.final_policy(), &config.backend.device())?;
    let results = run_set(
        &env.with_max_steps(EVALUATION_MAX_STEPS),
        &set.scenarios,
        0,
        &mut policy,
    )?;
    println!(
        "{}\n{}",
        Summary::markdown_header(),
        Summary::new(&results).markdown_row("example")
    );
    Ok(())
}
