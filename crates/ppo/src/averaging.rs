//! Weight averaging of a stage's late policies (stochastic weight averaging, Izmailov et al.
//! 2018; for policy gradients, Nikishin et al. 2018): the policy a stage ends with is the
//! parameter-wise mean of the policies it passed through every `every` steps from `from` on,
//! instead of whichever one the last update left.
//!
//! In footstep3d with obstacles a run's policies wander from one 250 k-step snapshot to the
//! next by about ±0.02 in success and fall rate, each failing in scenarios of its own; the
//! mean of four succeeded and fell better than three of them, so the stage no longer ends on
//! whatever the last update left (docs/policies/footstep3d-obstacles/README.md). The
//! members are kept on disk (`average-members/<steps>-steps/` in the stage's run directory)
//! so that a stopped stage resumes with them.

use crate::run_dir::RunDir;
use crate::saved::{META_FILE, Policy, PolicyIoError, PolicyMeta};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// When a stage keeps the policies it averages: every `every` steps from `from` on (the
/// first iteration at or past each multiple of `every`), and at its end.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Averaging {
    /// The first step count whose policy joins the mean.
    pub from: u64,
    /// Steps between the members.
    pub every: u64,
}

impl Averaging {
    /// Checks the schedule against a stage of `n_timesteps` steps; the error names the key.
    pub fn validate(&self, n_timesteps: u64) -> Result<(), String> {
        if self.every == 0 {
            return Err("`average.every` must be at least 1 step".into());
        }
        if self.from >= n_timesteps {
            return Err(format!(
                "`average.from` = {} must be below the stage's n_timesteps ({n_timesteps})",
                self.from
            ));
        }
        Ok(())
    }

    /// The members kept in `run` so far, in order of their steps.
    pub fn members(run: &RunDir) -> std::io::Result<Vec<PathBuf>> {
        let dir = run.average_members();
        let mut members: Vec<(u64, PathBuf)> = std::fs::read_dir(&dir)?
            .filter_map(|entry| {
                let path = entry.ok()?.path();
                let steps = path
                    .file_name()?
                    .to_str()?
                    .strip_suffix("-steps")?
                    .parse()
                    .ok()?;
                path.join(META_FILE).is_file().then_some((steps, path))
            })
            .collect();
        members.sort();
        Ok(members.into_iter().map(|(_, path)| path).collect())
    }

    /// Writes the mean of `run`'s members into its `final/` ([`write_mean`]); returns how
    /// many were averaged.
    pub fn write_final(run: &RunDir) -> Result<usize, PolicyIoError> {
        let members = Self::members(run).map_err(|source| PolicyIoError::Io {
            path: run.average_members(),
            source,
        })?;
        if members.is_empty() {
            return Err(PolicyIoError::Format {
                path: run.average_members(),
                message: "no policies kept, so there is no mean to write; remove the stage's \
                          directory and resume the run to train the stage again"
                    .into(),
            });
        }
        write_mean(&members, &run.final_policy())?;
        Ok(members.len())
    }
}

/// Loads the policies in `dirs` (one or more, of one shape, observation normaliser and
/// environment; training-only options such as a fall penalty may differ)
/// and saves their parameter-wise mean ([`Policy::averaged`]) to `out`, described as the last
/// one with every member's steps ([`Policy::averaged_meta`]); returns that description.
pub fn write_mean(dirs: &[PathBuf], out: &Path) -> Result<PolicyMeta, PolicyIoError> {
    let device = crate::config::Backend::Flex.device();
    let (mut policies, mut metas): (Vec<Policy>, Vec<PolicyMeta>) = (Vec::new(), Vec::new());
    for dir in dirs {
        let (policy, meta) = Policy::load(dir, &device)?;
        let differs = |what: &str, detail: String| PolicyIoError::Format {
            path: dir.clone(),
            message: format!(
                "its {what} differs from {}'s{detail}; only policies of one {what} can be \
                 averaged",
                dirs[0].display()
            ),
        };
        if let (Some(first), Some(first_meta)) = (policies.first(), metas.first()) {
            if first.spec() != policy.spec() {
                return Err(differs("network shape", String::new()));
            }
            if first.normalizer() != policy.normalizer() {
                return Err(differs("observation normaliser", String::new()));
            }
            // footstep2d and footstep3d policies have one shape but drive different robots.
            if first_meta.env.name != meta.env.name {
                let detail = format!(
                    " ({}, not {})",
                    meta.env.name.as_str(),
                    first_meta.env.name.as_str()
                );
                return Err(differs("environment", detail));
            }
        }
        policies.push(policy);
        metas.push(meta);
    }
    let (Some(meta), Some(mean)) = (Policy::averaged_meta(&metas), Policy::averaged(&policies))
    else {
        return Err(PolicyIoError::Format {
            path: out.to_path_buf(),
            message: "no policies to average".into(),
        });
    };
    mean.save(out, &meta)?;
    Ok(meta)
}
