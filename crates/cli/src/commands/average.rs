//! `cli average`: the parameter-wise mean of several policies of one run (stochastic weight
//! averaging), such as its `--save-freq` snapshots late in training, as one policy directory.

use anyhow::bail;
use ppo::policy_dir;
use std::io::Write;
use std::path::PathBuf;

/// Options of `cli average`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The policies (run or policy directories), two or more of one shape, normaliser and
    /// environment, e.g. the snapshots of one run after the same initial policy. Comma- or
    /// space-separated, so a shell glob such as `RUN/stage-2-footstep3d/snapshots/*` works.
    #[arg(long, value_delimiter = ',', num_args = 1.., required = true)]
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
        bail!("--policies: give two or more policies to average");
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

#[cfg(test)]
mod tests {
    use crate::{Cli, Command};
    use clap::Parser;
    use std::path::PathBuf;

    fn policies(args: &[&str]) -> Vec<PathBuf> {
        let cli = Cli::try_parse_from(["cli", "average"].iter().chain(args)).unwrap();
        match cli.command {
            Command::Average(a) => a.policies,
            other => panic!("parsed as {other:?}"),
        }
    }

    #[test]
    fn policies_may_be_given_comma_or_space_separated() {
        let expected: Vec<PathBuf> = ["a", "b", "c"].map(PathBuf::from).to_vec();
        assert_eq!(policies(&["--policies", "a,b,c", "--out", "o"]), expected);
        assert_eq!(
            policies(&["--policies", "a", "b", "c", "--out", "o"]),
            expected
        );
        assert_eq!(
            policies(&["--out", "o", "--policies", "a", "b,c"]),
            expected
        );
    }
}
