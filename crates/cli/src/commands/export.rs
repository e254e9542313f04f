//! `cli export`: a trained policy as an ONNX graph for ONNX runtimes, and as safetensors
//! weights plus a JSON description that a robot-side program in any language can run (see
//! `ppo::export` and `ppo::onnx` for the formats).

use ppo::export::{EXPORT_META_FILE, EXPORT_WEIGHTS_FILE};
use ppo::onnx::ONNX_FILE;
use ppo::policy_dir;
use ppo::saved::Policy;
use std::io::Write;
use std::path::PathBuf;

/// Options of `cli export`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The policy: a run directory (its final/, best/ or checkpoint/) or a policy directory.
    #[arg(long)]
    pub policy: PathBuf,
    /// The export directory (created if needed; its three files are replaced atomically).
    #[arg(long)]
    pub out: PathBuf,
}

/// Exports and says where the files went.
pub fn run(args: &Args, out: &mut dyn Write) -> anyhow::Result<()> {
    let dir = policy_dir(&args.policy)?;
    let (policy, meta) = Policy::load(&dir, &ppo::config::Backend::Flex.device())?;
    let exported = policy.export(&meta, &args.out)?;
    writeln!(
        out,
        "exported {} ({} policy, {} observations -> {} actions, {} layers) to {}/{{{ONNX_FILE},{EXPORT_WEIGHTS_FILE},{EXPORT_META_FILE}}}",
        dir.display(),
        exported.distribution.name(),
        exported.observation.dim,
        exported.action.dim,
        exported.network.layers.len(),
        args.out.display()
    )?;
    Ok(())
}
