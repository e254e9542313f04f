//! A checkpoint restores the policy, the normaliser and the counters exactly.

use env::{Footstep2d, Footstep2dConfig};
use ppo::saved::EnvOptions;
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
    let options = EnvOptions {
        name: "footstep2d".into(),
        obstacles: false,
        noise: false,
    };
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
        resumed.deterministic_policy().actions(&obs),
        trainer.deterministic_policy().actions(&obs)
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
