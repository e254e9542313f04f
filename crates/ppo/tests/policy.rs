//! A `Policy` saved and loaded acts as before; a description that is not its own is refused.

use env::{EnvConfig, EnvName, Footstep2d, Footstep2dConfig};
use ppo::saved::Policy;
use ppo::{PpoConfig, Trainer};

#[test]
fn a_saved_policy_loads_to_the_same_actions_and_refuses_a_foreign_description() {
    let config = PpoConfig {
        n_envs: 2,
        n_steps: 64,
        batch_size: 64,
        n_epochs: 1,
        normalize: true,
        ..Default::default()
    };
    let envs = || {
        (0..2)
            .map(|_| Footstep2d::new(Footstep2dConfig::new(false, false)))
            .collect::<Vec<_>>()
    };
    let mut trainer = Trainer::new(config.clone(), envs(), 5).unwrap();
    trainer.iterate().unwrap();
    let env = EnvConfig::new(EnvName::Footstep2d, false, false);
    let dir = tempfile::tempdir().unwrap();
    let policy = trainer.policy();
    policy.save(dir.path(), &trainer.policy_meta(&env)).unwrap();

    let (loaded, meta) = Policy::load(dir.path(), &config.backend.device()).unwrap();
    assert_eq!(meta.timesteps, 128);
    assert_eq!(loaded.normalizer(), trainer.normalizer());
    let obs: Vec<f32> = (0..17 * 3).map(|i| (i % 7) as f32 * 0.3 - 1.0).collect();
    assert_eq!(loaded.actions(&obs), policy.actions(&obs));

    // The description of a trainer whose normaliser has other statistics does not fit.
    let other = Trainer::new(config, envs(), 6).unwrap();
    let err = policy
        .save(&dir.path().join("other"), &other.policy_meta(&env))
        .unwrap_err();
    assert!(err.to_string().contains("not the policy's"), "{err}");
}
