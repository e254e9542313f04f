//! `policy.onnx` run in tract, a pure-Rust ONNX runtime, gives the burn policy's actions on
//! observations from real episodes, for every head, activation and normalisation.

use env::{Env, EnvConfig, EnvName, Footstep2d, Footstep2dConfig};
use ppo::onnx::{
    META_ACTION_HIGH, META_DISTRIBUTION, META_OBSERVATION_LABELS, ONNX_FILE, ONNX_INPUT,
};
use ppo::policy::Activation;
use ppo::saved::{Policy, PolicyMeta};
use ppo::{DistributionKind, PpoConfig, Trainer};
use std::path::Path;
use tract_onnx::prelude::*;

/// Observations of footstep2d episodes driven by `policy` (a few hundred rows).
fn episode_observations(policy: &Policy, config: &EnvConfig) -> Vec<f32> {
    let mut env = Footstep2d::new(Footstep2dConfig::new(config.obstacles, config.noise));
    let dim = env.spec().observation.dim();
    let mut obs = vec![0.0; dim];
    let mut all = Vec::new();
    for episode in 0..8 {
        env.reset(Some(100 + episode), &mut obs).unwrap();
        for _ in 0..40 {
            all.extend_from_slice(&obs);
            let action = policy.actions(&obs);
            if env.step(&action, &mut obs).unwrap().done() {
                break;
            }
        }
    }
    all
}

/// Exports `policy`, runs the ONNX file in tract on `obs` and compares with the burn actions.
fn check_parity(policy: &Policy, meta: &PolicyMeta, obs: &[f32], what: &str) {
    let dir = tempfile::tempdir().unwrap();
    let exported = policy.export(meta, dir.path()).unwrap();
    let (dim, act_dim) = (exported.observation.dim, exported.action.dim);
    let rows = obs.len() / dim;
    let model = tract_onnx::onnx()
        .model_for_path(dir.path().join(ONNX_FILE))
        .unwrap_or_else(|e| panic!("{what}: tract reads the file: {e:?}"));
    let property = |key: &str| {
        let value = &model.properties[&format!("onnx.metadata_props.{key}")];
        value
            .try_as_plain_ram()
            .unwrap()
            .to_scalar::<String>()
            .unwrap()
            .clone()
    };
    let labels: Vec<String> = serde_json::from_str(&property(META_OBSERVATION_LABELS)).unwrap();
    assert_eq!(labels, exported.observation.labels, "{what}");
    let high: Vec<f32> = serde_json::from_str(&property(META_ACTION_HIGH)).unwrap();
    assert_eq!(high, exported.action.high, "{what}");
    assert_eq!(property(META_DISTRIBUTION), exported.distribution.name());
    assert_eq!(model.input_outlets().unwrap().len(), 1);
    assert_eq!(
        model.node(model.input_outlets().unwrap()[0].node).name,
        ONNX_INPUT
    );

    let runnable = model.into_optimized().unwrap().into_runnable().unwrap();
    let input = Tensor::from_shape(&[rows, dim], obs).unwrap();
    let output = runnable.run(tvec!(input.into())).unwrap();
    let onnx: Vec<f32> = output[0]
        .to_plain_array_view::<f32>()
        .unwrap()
        .iter()
        .copied()
        .collect();
    let burn = policy.actions(obs);
    assert_eq!(onnx.len(), rows * act_dim, "{what}");
    let worst = onnx
        .iter()
        .zip(&burn)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f32, f32::max);
    assert!(
        worst <= 1e-5,
        "{what}: ONNX and burn actions differ by {worst}"
    );
    // The check has teeth: a policy that is not the exported one differs by far more.
    let shifted: Vec<f32> = obs.iter().map(|v| v + 0.5).collect();
    let other = policy.actions(&shifted);
    assert!(
        other.iter().zip(&onnx).any(|(a, b)| (a - b).abs() > 1e-3),
        "{what}"
    );
}

#[test]
fn onnx_actions_match_the_burn_policy_for_every_head_activation_and_normalisation() {
    let env = EnvConfig::new(EnvName::Footstep2d, false, false);
    for distribution in [DistributionKind::Beta, DistributionKind::Gaussian] {
        for activation in [Activation::Tanh, Activation::Relu] {
            for normalize in [false, true] {
                let what = format!("{distribution:?} {activation:?} normalize={normalize}");
                let config = PpoConfig {
                    n_envs: 2,
                    n_steps: 128,
                    batch_size: 64,
                    n_epochs: 2,
                    learning_rate: ppo::config::Schedule::Constant(1e-3),
                    normalize,
                    activation_fn: activation,
                    distribution,
                    ..Default::default()
                };
                let envs = (0..2)
                    .map(|_| Footstep2d::new(Footstep2dConfig::new(false, false)))
                    .collect();
                let mut trainer = Trainer::new(config, envs, 7).unwrap();
                trainer.iterate().unwrap();
                let policy = trainer.policy();
                let obs = episode_observations(&policy, &env);
                assert!(
                    obs.len() >= 100 * 17,
                    "{what}: {} observations",
                    obs.len() / 17
                );
                check_parity(&policy, &trainer.policy_meta(&env), &obs, &what);
            }
        }
    }
}

#[test]
fn onnx_of_the_committed_2d_policy_matches_it() {
    let dir = Path::new("../../docs/policies/footstep2d/final");
    let (policy, meta) = Policy::load(dir, &ppo::config::Backend::Flex.device()).unwrap();
    let obs = episode_observations(&policy, &meta.env);
    check_parity(&policy, &meta, &obs, "docs/policies/footstep2d");
}
