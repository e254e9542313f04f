//! One module per subcommand, each with its clap `Args` and a `run` function.

pub mod bench;
pub mod eval;
pub mod export;
pub mod hpo;
pub mod render;
pub mod replay;
pub mod report;
pub mod scenarios;
pub mod train;
pub mod tune_baseline;

/// The environments a command can run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum EnvName {
    /// The fast geometric footstep model (thesis §5.1.1).
    Footstep2d,
    /// The walking engine driving the simulated Wolfgang-OP (thesis §5.1.2); same spaces as
    /// footstep2d, about 200 steps/s instead of 100 000.
    Footstep3d,
    /// Gymnasium's Pendulum-v1, to check the learner on a task with known results.
    Pendulum,
}

impl EnvName {
    /// The name as the command line spells it.
    pub fn name(self) -> &'static str {
        match self {
            EnvName::Footstep2d => "footstep2d",
            EnvName::Footstep3d => "footstep3d",
            EnvName::Pendulum => "pendulum",
        }
    }
}

/// The footstep task's options, shared by every command that builds a footstep environment.
#[derive(Clone, Copy, Debug, clap::Args)]
pub struct TaskArgs {
    /// Obstacles: 36 rays in the observation and the obstacle reward weights (thesis §5.1).
    #[arg(long)]
    pub obstacles: bool,
    /// Localization noise on the observed pose (thesis §6.1).
    #[arg(long)]
    pub noise: bool,
}

impl TaskArgs {
    /// A training-configured `Footstep2d` with these options.
    pub fn footstep2d(self) -> env::Footstep2d {
        env::Footstep2d::new(env::Footstep2dConfig::new(self.obstacles, self.noise))
    }

    /// A training-configured `Footstep3d` with these options.
    pub fn footstep3d(self) -> anyhow::Result<env::Footstep3d> {
        Ok(env::Footstep3d::new(env::Footstep3dConfig::new(
            self.obstacles,
            self.noise,
        ))?)
    }
}
