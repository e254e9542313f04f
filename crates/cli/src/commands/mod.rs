//! One module per subcommand, each with its clap `Args` and a `run` function.

pub mod average;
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
pub mod walk;

pub use env::EnvName;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};

/// The process's Ctrl-C flag, for `cli train` and `cli hpo`: one handler for the process's
/// lifetime (a second cannot be installed; tests and recipes run several in one process).
pub fn stop_flag() -> ppo::StopFlag {
    static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();
    let flag = FLAG.get_or_init(|| {
        let flag = Arc::new(AtomicBool::new(false));
        let set = flag.clone();
        let _ = ctrlc::set_handler(move || set.store(true, Ordering::SeqCst));
        flag
    });
    ppo::StopFlag(flag.clone())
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
    /// The environment `name` with these options and every other option at its default.
    pub fn env(self, name: EnvName) -> env::EnvConfig {
        env::EnvConfig::new(name, self.obstacles, self.noise)
    }
}
