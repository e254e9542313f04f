//! `cli average`: the parameter-wise mean of several policies of one run (stochastic weight
//! averaging), such as its `--save-freq` snapshots late in training, as one policy directory.

use anyhow::bail;
use ppo::policy_dir;
use std::io::Write;
use std::path::PathBuf;

/// Options of `cli average`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The policies (run or policy directories), two or more of one shape and normaliser,
    /// e.g. the snapshots of one run after the same initial policy.
    #[arg(long, value_delimiter = ',', required = true)]
    pub policies: Vec<PathBuf>,
    /// The policy directory to write (created if needed; its files are replaced atomically).
    /// It takes the description (environment, steps) of the last policy given, with the
    /// steps of every one.
    #[arg(long)]
    pub out: PathBuf,
}

/// Averages and says what went where.
pub fn run(args: &Args, out: &mut dyn Write) -> anyhow::Result<()> {
    if args.policies.len() < 2 {
        bail!("--policies: give two or more policies to average, comma-separated");
    }
    let dirs = args
        .policies
        .iter()
        .map(|path| policy_dir(path))
        .collect::<Result<Vec<_>, _>>()?;
    let meta = ppo::averaging::write_mean(&dirs, &args.out)?;
    writeln!(
        out,
        "averaged {} policies into {} ({})",
        dirs.len(),
        args.out.display(),
        meta.describe()
    )?;
    Ok(())
}
