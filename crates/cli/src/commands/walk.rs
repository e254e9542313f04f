//! `cli walk`: the walking engine on its own, from a list of footsteps or a velocity: the
//! planned trunk and foot trajectories as a figure and, with `--physics`, the simulated robot
//! drawn over the plan and the footstep gap of every step printed (thesis §3.3, §9).

use anyhow::{Context, anyhow, bail};
use env::footstep3d::walking::simulate;
use physics::WorldConfig;
use std::io::Write;
use std::path::PathBuf;
use viz::walk::draw_walk;
use walk::WalkParams;
use walk::record::{WalkCommand, WalkRecord, record};

/// Options of `cli walk`.
#[derive(Debug, clap::Args)]
#[command(group = clap::ArgGroup::new("command").required(true).args(["steps", "velocity"]))]
pub struct Args {
    /// Footsteps "x,y,θ;x,y,θ;…" of alternating feet, left first: each an offset [m, m, rad]
    /// of the flying foot from its resting pose beside the support foot (spec §1); the
    /// environments' actions reach |x| ≤ 0.156, |y| ≤ 0.103, |θ| ≤ 0.764.
    #[arg(long, allow_hyphen_values = true)]
    pub steps: Option<String>,
    /// Velocity mode: "vx,vy,ω" [m/s, m/s, rad/s] for --seconds, then stop.
    #[arg(long, allow_hyphen_values = true)]
    pub velocity: Option<String>,
    /// How long to walk in velocity mode [s].
    #[arg(long, default_value_t = 4.0)]
    pub seconds: f64,
    /// Also simulate the robot (rapier, the footstep3d defaults) and draw it over the plan.
    #[arg(long)]
    pub physics: bool,
    /// The PNG to write.
    #[arg(long, default_value = "walk.png")]
    pub out: PathBuf,
}

/// Walks, draws and (with --physics) prints the gap per step.
pub fn run(args: &Args, out: &mut dyn Write) -> anyhow::Result<()> {
    let command = match (&args.steps, &args.velocity) {
        (Some(steps), _) => steps.parse().map_err(|e| anyhow!("--steps: {e}"))?,
        (None, Some(v)) => {
            WalkCommand::velocity(v, args.seconds).map_err(|e| anyhow!("--velocity: {e}"))?
        }
        (None, None) => bail!("give --steps or --velocity"),
    };
    let params = WalkParams::default();
    let world = WorldConfig::default();
    let recorded: WalkRecord = if args.physics {
        simulate(world, params, &command).context("simulating the walk")?
    } else {
        record(params, &command, world.dt, |_| {
            Ok::<_, walk::WalkError>(None)
        })?
    };
    let what = match &command {
        WalkCommand::Footsteps(s) => format!("{} footsteps", s.len()),
        WalkCommand::Velocity {
            velocity: v,
            seconds,
        } => {
            format!("({}, {}, {}) for {seconds} s", v.x, v.y, v.yaw)
        }
    };
    let title = format!(
        "{what}: planned{}",
        if args.physics {
            " (thin) and simulated (thick)"
        } else {
            ""
        }
    );
    draw_walk(&recorded, &title, &args.out)?;
    if args.physics {
        writeln!(
            out,
            "| step | foot | t [s] | forward [m] | lateral [m] | yaw [rad] |"
        )?;
        writeln!(out, "|---|---|---|---|---|---|")?;
        for (k, (g, l)) in recorded.gaps().iter().zip(&recorded.landings).enumerate() {
            writeln!(
                out,
                "| {k} | {:?} | {:.2} | {:+.4} | {:+.4} | {:+.4} |",
                g.foot, l.t, g.forward, g.lateral, g.yaw
            )?;
        }
        if let Some(t) = recorded.fell_at {
            writeln!(out, "the robot fell at {t:.2} s")?;
        }
    }
    let end = recorded.planned.last().map_or(0.0, |s| s.t);
    writeln!(
        out,
        "{} landings in {end:.2} s; figure in {}",
        recorded.landings.len(),
        args.out.display()
    )?;
    Ok(())
}
