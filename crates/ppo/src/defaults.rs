//! Training files: the tuned defaults per environment (`crates/ppo/configs/`, embedded),
//! overridden key by key by a user's TOML file with stable-baselines3 / rl-zoo key names and an
//! `[env]` table with every option of the environment ([`EnvConfig`]).

use crate::config::PpoConfig;
use env::{EnvConfig, EnvName};
use std::path::Path;

/// The tuned defaults of an environment, as TOML.
pub fn embedded(env: EnvName) -> &'static str {
    match env {
        EnvName::Footstep2d => include_str!("../configs/footstep2d.toml"),
        EnvName::Footstep3d => include_str!("../configs/footstep3d.toml"),
        EnvName::Pendulum => include_str!("../configs/pendulum.toml"),
    }
}

/// The keys the footstep task with obstacles changes in an environment's tuned defaults.
pub fn obstacle_overrides(env: EnvName) -> Option<&'static str> {
    match env {
        EnvName::Footstep2d => Some(include_str!("../configs/footstep2d-obstacles.toml")),
        EnvName::Footstep3d | EnvName::Pendulum => None,
    }
}

/// The tuned hyperparameters of `env` (with its obstacle settings if it has obstacles).
pub fn tuned(env: &EnvConfig) -> PpoConfig {
    tuned_with(env, toml::Table::new()).expect("the embedded defaults are valid")
}

fn tuned_with(env: &EnvConfig, user: toml::Table) -> Result<PpoConfig, String> {
    let parse = |text: &str| -> toml::Table {
        toml::from_str(text).expect("embedded defaults are valid TOML")
    };
    let mut table = parse(embedded(env.name));
    if let Some(extra) = obstacle_overrides(env.name).filter(|_| env.obstacles) {
        table.extend(parse(extra));
    }
    table.extend(user);
    table.try_into().map_err(|e| e.to_string())
}

/// What a command line says of the environment; it takes precedence over the file's `[env]`.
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
/// file's `[env]` table, the hyperparameters from the environment's tuned defaults with the
/// file's keys replacing theirs. Errors name the file and the key.
pub fn resolve(choice: EnvChoice, user: Option<&Path>) -> Result<(PpoConfig, EnvConfig), String> {
    match user {
        Some(path) => {
            let origin = path.display().to_string();
            resolve_table(choice, read_table(path)?, &origin)
        }
        None => resolve_table(choice, toml::Table::new(), ""),
    }
}

/// A training file's TOML table; errors name the file.
pub fn read_table(path: &Path) -> Result<toml::Table, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    toml::from_str::<toml::Table>(&text)
        .map_err(|e| format!("{}: {}", path.display(), e.to_string().trim_end()))
}

/// [`resolve`] of a training file already read; errors start with `origin` (the file, or
/// the file and its stage) unless it is empty.
pub fn resolve_table(
    choice: EnvChoice,
    mut user_table: toml::Table,
    origin: &str,
) -> Result<(PpoConfig, EnvConfig), String> {
    let in_file = |what: &str| match origin {
        "" => what.to_string(),
        origin => format!("{origin}: {what}"),
    };
    let mut env: EnvConfig = match user_table.remove("env") {
        Some(table) => table
            .try_into()
            .map_err(|e| in_file(&format!("[env]: {}", e.to_string().trim_end())))?,
        None => EnvConfig::default(),
    };
    if let Some(name) = choice.name {
        env.name = name;
    }
    env.obstacles |= choice.obstacles;
    env.noise |= choice.noise;
    let env = env.resolved();
    env.validate().map_err(|e| in_file(&e.to_string()))?;
    // The user's keys on their own first, so unknown keys and wrong types are named.
    user_table
        .clone()
        .try_into::<PpoConfig>()
        .map_err(|e| in_file(e.to_string().trim_end()))?;
    let config = tuned_with(&env, user_table).map_err(|e| in_file(&e))?;
    Ok((config, env))
}

/// A configuration as TOML, as written into a run directory's `config.toml`: the
/// hyperparameters, then (if given) the `[env]` table; [`resolve`] reads it back.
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_environment_has_valid_tuned_defaults_and_obstacles_change_them() {
        for name in [EnvName::Footstep2d, EnvName::Footstep3d, EnvName::Pendulum] {
            tuned(&EnvConfig::new(name, false, false))
                .validate()
                .unwrap();
        }
        let plain = tuned(&EnvConfig::new(EnvName::Footstep2d, false, false));
        let obstacles = tuned(&EnvConfig::new(EnvName::Footstep2d, true, false));
        assert_ne!(plain, obstacles);
        let (resolved, env) = resolve(
            EnvChoice {
                obstacles: true,
                ..EnvChoice::default()
            },
            None,
        )
        .unwrap();
        assert_eq!((resolved, env.obstacles), (obstacles, true));
    }
}
