//! `cli average`: the parameter-wise mean of several policies of one run (stochastic weight
//! averaging), such as its `--save-freq` snapshots late in training, as one policy directory.

use anyhow::{Context, bail};
use ppo::policy_dir;
use ppo::saved::Policy;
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
    let device = ppo::config::Backend::Flex.device();
    let (mut policies, mut metas): (Vec<Policy>, _) = (Vec::new(), Vec::new());
    for path in &args.policies {
        let dir = policy_dir(path)?;
        let (policy, its_meta) =
            Policy::load(&dir, &device).with_context(|| format!("loading {}", dir.display()))?;
        if let Some(first) = policies.first()
            && (first.spec() != policy.spec() || first.normalizer() != policy.normalizer())
        {
            bail!(
                "{}: its network or observation normaliser differs from {}'s; only policies \
                 of one shape and one normaliser can be averaged",
                dir.display(),
                args.policies[0].display()
            );
        }
        policies.push(policy);
        metas.push(its_meta);
    }
    let meta = Policy::averaged_meta(&metas).expect("checked: two or more policies");
    let mean = Policy::averaged(&policies).expect("checked: one shape and one normaliser");
    mean.save(&args.out, &meta)?;
    writeln!(
        out,
        "averaged {} policies into {} ({})",
        policies.len(),
        args.out.display(),
        meta.describe()
    )?;
    Ok(())
}
