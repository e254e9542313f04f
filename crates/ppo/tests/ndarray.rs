//! The ndarray backend (feature `ndarray`, built and run by CI): it trains, and its policy
//! acts as the flex backend's does from the same weights.
#![cfg(feature = "ndarray")]

use env::{EnvConfig, EnvName};
use ppo::config::Backend;
use ppo::saved::Policy;
use ppo::{PpoConfig, Trainer};

#[test]
fn the_ndarray_backend_trains_and_acts_as_flex_does() {
    let env = EnvConfig::new(EnvName::Footstep2d, false, false);
    let config = PpoConfig {
        n_envs: 2,
        n_steps: 64,
        batch_size: 64,
        n_epochs: 2,
        backend: Backend::Ndarray,
        ..Default::default()
    };
    let mut trainer = Trainer::new(config, env.build_many(2).unwrap(), 3).unwrap();
    let log = trainer.iterate().unwrap();
    assert!(
        log.value_loss.is_finite() && log.approx_kl.is_finite(),
        "{log:?}"
    );
    let dir = tempfile::tempdir().unwrap();
    trainer.save_policy(dir.path(), &env).unwrap();
    let obs: Vec<f32> = (0..17 * 4)
        .map(|i| ((i * 7) % 11) as f32 * 0.15 - 0.7)
        .collect();
    let act = |backend: Backend| {
        let (policy, _) = Policy::load(dir.path(), &backend.device()).unwrap();
        policy.actions(&obs)
    };
    let (flex, ndarray) = (act(Backend::Flex), act(Backend::Ndarray));
    for (a, b) in flex.iter().zip(&ndarray) {
        assert!((a - b).abs() < 1e-5, "{flex:?} vs {ndarray:?}");
    }
}
