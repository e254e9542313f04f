//! Training files: the embedded tuned defaults per environment, overridden key by key by the
//! user's TOML file (stable-baselines3 / rl-zoo key names, plus an `[env]` table with every
//! option of the environment, `env::EnvConfig`).

use anyhow::{Context, anyhow};
use env::{EnvConfig, EnvName};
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

/// What the command line says of the environment; it takes precedence over `[env]`.
#[derive(Clone, Copy, Debug, Default)]
pub struct EnvChoice {
    /// `--env`, if given.
    pub name: Option<EnvName>,
    /// `--obstacles`.
    pub obstacles: bool,
    /// `--noise`.
    pub noise: bool,
}

/// The hyperparameters and the environment of a run: the environment from `choice` and the
/// file's `[env]` table, the hyperparameters from the environment's tuned defaults (with its
/// obstacle settings if it has obstacles) with the file's keys replacing theirs.
pub fn resolve(choice: EnvChoice, user: Option<&Path>) -> anyhow::Result<(PpoConfig, EnvConfig)> {
    let mut user_table = match user {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("cannot read {}", path.display()))?;
            toml::from_str::<toml::Table>(&text)
                .map_err(|e| anyhow!("{}: {}", path.display(), e.to_string().trim_end()))?
        }
        None => toml::Table::new(),
    };
    let in_file = |what: &str| match user {
        Some(path) => format!("{}: {what}", path.display()),
        None => what.to_string(),
    };
    let mut env: EnvConfig = match user_table.remove("env") {
        Some(table) => table.try_into().map_err(|e| {
            anyhow!(
                "{}",
                in_file(&format!("[env]: {}", e.to_string().trim_end()))
            )
        })?,
        None => EnvConfig::default(),
    };
    if let Some(name) = choice.name {
        env.name = name;
    }
    env.obstacles |= choice.obstacles;
    env.noise |= choice.noise;
    let env = env.resolved();
    env.validate()
        .map_err(|e| anyhow!("{}", in_file(&e.to_string())))?;

    // The user's keys on their own first, so unknown keys and wrong types are named.
    user_table
        .clone()
        .try_into::<PpoConfig>()
        .map_err(|e| anyhow!("{}", in_file(e.to_string().trim_end())))?;
    let parse = |text: &str| -> toml::Table {
        toml::from_str(text).expect("embedded defaults are valid TOML")
    };
    let mut table = parse(embedded_defaults(env.name));
    if let Some(extra) = obstacle_defaults(env.name).filter(|_| env.obstacles) {
        table.extend(parse(extra));
    }
    table.extend(user_table);
    let config: PpoConfig = table.try_into().context("embedded defaults")?;
    Ok((config, env))
}

/// A configuration as TOML, as written into a run directory's `config.toml`: the
/// hyperparameters, then (if given) the `[env]` table. `cli train --config` reads it back.
pub fn to_toml(config: &PpoConfig, env: Option<&EnvConfig>) -> String {
    #[derive(serde::Serialize)]
    struct EnvTable<'a> {
        env: &'a EnvConfig,
    }
    let ppo = toml::to_string(config).expect("a configuration always serialises");
    match env {
        Some(env) => {
            let env = toml::to_string(&EnvTable { env }).expect("an environment always serialises");
            format!("{ppo}\n{env}")
        }
        None => ppo,
    }
}
