//! The PPO update itself: it improves the surrogate objective on the data it was given, and
//! it stops with an error instead of training on non-finite numbers.

use env::{BoxSpace, Env, EnvError, EnvSpec, Footstep2d, Footstep2dConfig, Outcome, Transition};
use ppo::trainer::TrainError;
use ppo::{PpoConfig, Trainer};

fn small_config() -> PpoConfig {
    PpoConfig {
        n_envs: 4,
        n_steps: 64,
        batch_size: 256,
        n_epochs: 4,
        ent_coef: 0.0,
        ..Default::default()
    }
}

#[test]
fn an_update_on_a_fixed_batch_lowers_the_surrogate_loss() {
    for distribution in [ppo::DistributionKind::Beta, ppo::DistributionKind::Gaussian] {
        let config = PpoConfig {
            distribution,
            ..small_config()
        };
        let envs = (0..4)
            .map(|_| Footstep2d::new(Footstep2dConfig::new(false, false)))
            .collect();
        let mut trainer = Trainer::new(config, envs, 5).unwrap();
        trainer.collect_rollout().unwrap();
        // The update's log-probabilities are the rollout's, sample by sample (a constant
        // offset, e.g. a missing Jacobian term on one side, would show here).
        let worst = trainer
            .rollout_log_ratios()
            .iter()
            .fold(0.0f32, |m, r| m.max(r.abs()));
        assert!(worst < 1e-4, "{distribution:?}: log ratio up to {worst}");
        let before = trainer.surrogate_loss();
        // Every ratio is 1 and the normalised advantages have mean 0.
        assert!(before.abs() < 1e-5, "{distribution:?}: {before}");
        trainer.update().unwrap();
        let after = trainer.surrogate_loss();
        assert!(
            after < before - 1e-3,
            "{distribution:?}: {before} -> {after}"
        );
    }
}

/// An environment whose rewards (or, with `observations`, observations) turn NaN after a
/// few steps.
struct Poisoned {
    spec: EnvSpec,
    steps: u32,
    observations: bool,
    /// Steps before the numbers turn NaN.
    healthy: u32,
}

impl Env for Poisoned {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }
    fn reset(&mut self, _seed: Option<u64>, obs: &mut [f32]) -> Result<(), EnvError> {
        obs.fill(0.5);
        Ok(())
    }
    fn step(&mut self, _action: &[f32], obs: &mut [f32]) -> Result<Transition, EnvError> {
        self.steps += 1;
        let poisoned = self.steps > self.healthy;
        obs.fill(if poisoned && self.observations {
            f32::NAN
        } else {
            0.5
        });
        let reward = if poisoned && !self.observations {
            f32::NAN
        } else {
            1.0
        };
        Ok(Transition::new(
            reward,
            self.steps.is_multiple_of(20).then_some(Outcome::Timeout),
        ))
    }
}

fn poisoned(observations: bool) -> Vec<Poisoned> {
    poisoned_after(observations, 10)
}

fn poisoned_after(observations: bool, healthy: u32) -> Vec<Poisoned> {
    (0..4)
        .map(|_| Poisoned {
            spec: EnvSpec {
                name: "poisoned".into(),
                observation: BoxSpace::uniform(2, -1.0, 1.0),
                action: BoxSpace::uniform(1, -1.0, 1.0),
                max_episode_steps: 20,
            },
            steps: 0,
            observations,
            healthy,
        })
        .collect()
}

#[test]
fn non_finite_rewards_stop_training_with_an_error() {
    let mut trainer = Trainer::new(small_config(), poisoned(false), 0).unwrap();
    match trainer.iterate() {
        Err(TrainError::NonFinite { iteration, .. }) => assert_eq!(iteration, 1),
        other => panic!("expected a non-finite error, got {other:?}"),
    }
}

#[test]
fn non_finite_actions_stop_training_before_they_reach_the_environment() {
    let mut trainer = Trainer::new(small_config(), poisoned(true), 0).unwrap();
    match trainer.iterate() {
        Err(TrainError::NonFinite {
            what, iteration, ..
        }) => {
            assert_eq!((what, iteration), ("sampled action", 1));
        }
        other => panic!("expected a non-finite action, got {other:?}"),
    }
}

/// NaN rewards in the second rollout: `learn` stops with the quantity and the iteration
/// named, the checkpoint of the first iteration stays, and the run resumes from it.
#[test]
fn a_run_that_diverges_keeps_its_last_good_checkpoint_and_resumes_from_it() {
    use ppo::{CheckpointCallback, LearnError};
    let dir = tempfile::tempdir().unwrap();
    let ckpt = dir.path().join("checkpoint");
    // The environment label of the checkpoint's policy description (the poisoned
    // environment has no configuration of its own).
    let label = env::EnvConfig::new(env::EnvName::Pendulum, false, false);
    let mut trainer = Trainer::new(small_config(), poisoned_after(false, 100), 0).unwrap();
    let mut checkpoint = CheckpointCallback::new(&ckpt, label, std::time::Duration::ZERO);
    let err = ppo::learn(&mut trainer, 4096, &mut [&mut checkpoint]).unwrap_err();
    let message = err.to_string();
    assert!(
        matches!(
            err,
            LearnError::Train(TrainError::NonFinite { iteration: 2, .. })
        ),
        "{message}"
    );
    assert!(message.contains("iteration 2"), "{message}");
    // The checkpoint is the first iteration's, and training goes on from it.
    let mut resumed = Trainer::resume(&ckpt, poisoned_after(false, 1000)).unwrap();
    assert_eq!(resumed.num_timesteps(), 256);
    let log = resumed.iterate().unwrap();
    assert_eq!(log.timesteps, 512);
    assert!(log.value_loss.is_finite());
}
