//! A checkpoint restores the policy, the normaliser and the counters exactly.

use env::{EnvConfig, EnvName, Footstep2d, Footstep2dConfig, Footstep3d, Footstep3dConfig};
use ppo::{PpoConfig, Trainer};

fn envs(n: usize) -> Vec<Footstep2d> {
    (0..n)
        .map(|_| Footstep2d::new(Footstep2dConfig::new(false, false)))
        .collect()
}

#[test]
fn a_resumed_trainer_acts_exactly_like_the_saved_one() {
    let config = PpoConfig {
        n_envs: 2,
        n_steps: 64,
        batch_size: 64,
        n_epochs: 2,
        normalize: true,
        ..Default::default()
    };
    let mut trainer = Trainer::new(config, envs(2), 3).unwrap();
    trainer.iterate().unwrap();
    trainer.iterate().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let ckpt = dir.path().join("checkpoint");
    let options = EnvConfig::new(EnvName::Footstep2d, false, false);
    trainer.save_checkpoint(&ckpt, &options).unwrap();
    // Saving again replaces the checkpoint as a whole and leaves no temporary directory.
    trainer.save_checkpoint(&ckpt, &options).unwrap();
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);

    let resumed = Trainer::resume(&ckpt, envs(2)).unwrap();
    assert_eq!(resumed.num_timesteps(), 256);
    assert_eq!(resumed.normalizer(), trainer.normalizer());
    assert_eq!(resumed.config(), trainer.config());
    let obs: Vec<f32> = (0..17 * 5)
        .map(|i| ((i * 31) % 17) as f32 * 0.1 - 0.8)
        .collect();
    assert_eq!(
        resumed.policy().actions(&obs),
        trainer.policy().actions(&obs)
    );

    // A checkpoint for other environments is refused with the reason.
    let err = Trainer::resume(
        &ckpt,
        (0..2)
            .map(|_| Footstep2d::new(Footstep2dConfig::new(true, false)))
            .collect(),
    )
    .err()
    .unwrap()
    .to_string();
    assert!(err.contains("takes 17 observations"), "{err}");
    let err = Trainer::resume(&ckpt, envs(3)).err().unwrap().to_string();
    assert!(err.contains("n_envs = 2, not 3"), "{err}");
}

/// Runs 4 iterations straight and 2 + checkpoint + resume + 2 from the same seed, and asserts
/// that the resumed half logs the same figures and ends with the same weights and normaliser.
fn assert_resume_is_bit_identical<E: env::Env>(
    make: impl Fn(usize) -> Vec<E>,
    config: PpoConfig,
    options: &EnvConfig,
    seed: u64,
) {
    let figures = |log: &ppo::IterationLog| {
        [
            log.ep_rew_mean,
            log.ep_len_mean,
            log.success_rate,
            log.policy_gradient_loss,
            log.value_loss,
            log.entropy_loss,
            log.approx_kl,
            log.explained_variance,
        ]
    };
    let n = config.n_envs;
    let mut straight = Trainer::new(config.clone(), make(n), seed).unwrap();
    let logs: Vec<_> = (0..4)
        .map(|_| figures(&straight.iterate().unwrap()))
        .collect();

    let mut first = Trainer::new(config, make(n), seed).unwrap();
    first.iterate().unwrap();
    first.iterate().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let ckpt = dir.path().join("checkpoint");
    first.save_checkpoint(&ckpt, options).unwrap();
    drop(first);
    let mut resumed = Trainer::resume(&ckpt, make(n)).unwrap();
    let resumed_logs: Vec<_> = (0..2)
        .map(|_| figures(&resumed.iterate().unwrap()))
        .collect();
    assert_eq!(resumed_logs, logs[2..]);
    assert_eq!(
        resumed.model().actor().dense_layers(),
        straight.model().actor().dense_layers()
    );
    assert_eq!(resumed.normalizer(), straight.normalizer());
}

#[test]
fn a_resumed_run_continues_bit_for_bit() {
    // Noise makes the environments draw from their generators every step, so a resume that
    // restarted episodes or reseeded them would diverge at once.
    let noisy = |n: usize| -> Vec<Footstep2d> {
        (0..n)
            .map(|_| Footstep2d::new(Footstep2dConfig::new(false, true)))
            .collect()
    };
    let config = PpoConfig {
        n_envs: 3,
        n_steps: 50,
        batch_size: 50,
        n_epochs: 2,
        normalize: true,
        ..Default::default()
    };
    let options = EnvConfig::new(EnvName::Footstep2d, false, true);
    assert_resume_is_bit_identical(noisy, config, &options, 9);
}

#[test]
fn a_resumed_3d_run_continues_bit_for_bit() {
    // The simulated robot is saved mid-step (physics, walking engine) with the task: a resume
    // that rebuilt the world or restarted episodes would diverge at once. Short episodes
    // with noise, so that episodes end and restart from the restored generators too.
    let robots = |n: usize| -> Vec<Footstep3d> {
        (0..n)
            .map(|_| {
                let mut config = Footstep3dConfig::new(false, true);
                config.task.max_steps = 5;
                Footstep3d::new(config).unwrap()
            })
            .collect()
    };
    let config = PpoConfig {
        n_envs: 2,
        n_steps: 8,
        batch_size: 8,
        n_epochs: 2,
        normalize: true,
        ..Default::default()
    };
    let options = EnvConfig::new(EnvName::Footstep3d, false, true);
    assert_resume_is_bit_identical(robots, config, &options, 4);
}
