//! Hyperparameter files: the embedded tuned defaults per environment, overridden key by key
//! by the user's TOML file (stable-baselines3 / rl-zoo key names).

use crate::commands::EnvName;
use anyhow::Context;
use ppo::PpoConfig;
use std::path::Path;

/// The tuned defaults of an environment, as TOML.
pub fn embedded_defaults(env: EnvName) -> &'static str {
    match env {
        EnvName::Footstep2d => include_str!("../configs/footstep2d.toml"),
        EnvName::Footstep3d => include_str!("../configs/footstep3d.toml"),
        EnvName::Pendulum => include_str!("../configs/pendulum.toml"),
    }
}

/// The keys the footstep task with obstacles changes in an environment's tuned defaults.
pub fn obstacle_defaults(env: EnvName) -> Option<&'static str> {
    match env {
        EnvName::Footstep2d => Some(include_str!("../configs/footstep2d-obstacles.toml")),
        EnvName::Footstep3d | EnvName::Pendulum => None,
    }
}

/// The environment's defaults (with its obstacle settings if `obstacles`), with the keys of
/// `user` (if any) replacing theirs.
pub fn resolve(env: EnvName, obstacles: bool, user: Option<&Path>) -> anyhow::Result<PpoConfig> {
    let parse = |text: &str| -> toml::Table {
        toml::from_str(text).expect("embedded defaults are valid TOML")
    };
    let mut table = parse(embedded_defaults(env));
    if let Some(extra) = obstacle_defaults(env).filter(|_| obstacles) {
        table.extend(parse(extra));
    }
    if let Some(path) = user {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read {}", path.display()))?;
        // Parse the user's file on its own first, so unknown keys and wrong types are reported
        // with its line and column.
        toml::from_str::<PpoConfig>(&text)
            .map_err(|e| anyhow::anyhow!("{}: {}", path.display(), e.to_string().trim_end()))?;
        let user: toml::Table = toml::from_str(&text).expect("parsed above");
        table.extend(user);
    }
    let config: PpoConfig = table.try_into().context("embedded defaults")?;
    Ok(config)
}

/// The configuration as TOML, as written into a run directory.
pub fn to_toml(config: &PpoConfig) -> String {
    toml::to_string(config).expect("a configuration always serialises")
}
