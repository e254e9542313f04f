//! One module per subcommand, each with its clap `Args` and a `run` function.

pub mod bench;
pub mod eval;
pub mod hpo;
pub mod replay;
pub mod scenarios;
pub mod train;

/// The environments a command can run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum EnvName {
    /// The fast geometric footstep model (thesis §5.1.1).
    Footstep2d,
    /// Gymnasium's Pendulum-v1, to check the learner on a task with known results.
    Pendulum,
}

impl EnvName {
    /// The name as the command line spells it.
    pub fn name(self) -> &'static str {
        match self {
            EnvName::Footstep2d => "footstep2d",
            EnvName::Pendulum => "pendulum",
        }
    }
}
