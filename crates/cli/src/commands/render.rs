//! `cli render`: one episode of a scenario set, driven by a policy or the baseline, in the 2D
//! model or the simulated robot: the top view as a PNG (thesis Figure 5.1), or in footstep3d
//! the simulated robot in 3D — a GIF animation, one PNG frame, or an animated glTF scene.

use super::eval::{ControllerKind, Loaded, RunArgs};
use anyhow::bail;
use baseline::{BaselineController, PlanRecorder};
use env::evaluation::Controller;
use env::evaluation::film::film_episode;
use env::evaluation::trace::trace_in;
use env::{EnvName, Outcome, ScenarioSet};
use std::io::Write;
use std::path::{Path, PathBuf};
use viz::episode::{EpisodeTrace, PlanOverlay, draw_episode};
use viz::robot3d::{Camera, View, draw_film_frame, draw_film_gif};

/// Options of `cli render`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The controller, scenarios and environment (in footstep3d the footsteps drawn are where
    /// the simulated feet landed).
    #[command(flatten)]
    pub run: RunArgs,
    /// Which scenario of the set (0-based).
    #[arg(long, default_value_t = 0)]
    pub index: usize,
    /// Baseline only: draw the costmap, global path and carrot of the plan made at this step.
    #[arg(long, default_value_t = 0)]
    pub plan_step: u32,
    /// The file to write, by extension: `.png` the top view (with --view, one frame of the
    /// 3D view); footstep3d only: `.gif` the 3D animation, `.glb` an animated glTF scene
    /// that 3D viewers (Blender, three.js, …) play.
    #[arg(long, default_value = "episode.png")]
    pub out: PathBuf,
    /// How the 3D view is drawn.
    #[command(flatten)]
    pub view: ViewArgs,
}

/// Options of the 3D view of footstep3d episodes.
#[derive(Clone, Debug, clap::Args)]
pub struct ViewArgs {
    /// The 3D view's camera [default: perspective]; with a `.png` file, one frame of the 3D
    /// view instead of the top view.
    #[arg(long, value_enum)]
    pub view: Option<View>,
    /// Simulated seconds between frames (rounded to whole physics steps, 12 ms by default); the GIF plays
    /// in real time.
    #[arg(long, default_value_t = 0.04)]
    pub frame_interval: f64,
    /// `.png` of the 3D view: the frame to draw (0-based) [default: the last].
    #[arg(long)]
    pub frame: Option<usize>,
    /// Image size of the 3D view in pixels, WIDTHxHEIGHT (each 64 to 4096).
    #[arg(long, default_value = "640x480", value_parser = viz::robot3d::parse_size)]
    pub size: (u32, u32),
}

impl ViewArgs {
    /// The options as a film style.
    pub fn style(&self) -> viz::report::FilmStyle {
        let view = self.view.unwrap_or(View::Perspective);
        viz::report::FilmStyle {
            view,
            size: self.size,
            frame_interval: self.frame_interval,
        }
    }
}

/// What a file extension asks for.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Picture {
    TopView,
    Frame,
    Gif,
    Glb,
}

fn picture(out: &Path, view: &ViewArgs, env: EnvName) -> anyhow::Result<Picture> {
    let extension = out.extension().and_then(|e| e.to_str()).unwrap_or("");
    let picture = match extension.to_ascii_lowercase().as_str() {
        "png" if view.view.is_some() => Picture::Frame,
        "png" => Picture::TopView,
        "gif" => Picture::Gif,
        "glb" => Picture::Glb,
        _ => bail!(
            "--out {}: the file must end in .png, .gif or .glb",
            out.display()
        ),
    };
    if picture != Picture::TopView && env != EnvName::Footstep3d {
        bail!(
            "--out {}: the 3D view shows the simulated robot; add --env footstep3d (this \
             episode runs in {env})",
            out.display()
        );
    }
    Ok(picture)
}

/// Draws scenario `index` of `set` as `out` asks and returns how the episode ended and its
/// steps. `plan_step` is the baseline's step whose plan the top view shows.
pub fn render_episode(
    run: &RunArgs,
    loaded: &mut Loaded,
    set: &ScenarioSet,
    index: usize,
    (plan_step, view): (u32, &ViewArgs),
    out: &Path,
) -> anyhow::Result<(Outcome, usize)> {
    let picture = picture(out, view, loaded.env.name)?;
    let baseline_controller =
        BaselineController::new(run.baseline.params()?, loaded.env.walk_params());
    let mut recording = PlanRecorder::new(baseline_controller, plan_step);
    let baseline = run.controller == ControllerKind::Baseline;
    let controller: &mut dyn Controller = if baseline {
        &mut recording
    } else {
        loaded.controller.as_mut()
    };
    let title = |outcome: Outcome, steps: usize| {
        format!(
            "{} in {}, scenario {index} of {}: {} after {steps} steps",
            loaded.label,
            loaded.env.name,
            run.scenarios.display(),
            outcome.name(),
        )
    };
    if picture == Picture::TopView {
        let trace = trace_in(&loaded.env, set, index, run.seed, controller)?;
        let (outcome, steps) = (trace.outcome, trace.steps());
        let mut figure =
            EpisodeTrace::new(set.scenarios[index].clone(), trace, title(outcome, steps));
        figure.overlay = recording
            .plan()
            .filter(|_| baseline)
            .map(|p| PlanOverlay::of(&p));
        draw_episode(&figure, out)?;
        return Ok((outcome, steps));
    }
    let film = film_episode(
        &loaded.env,
        set,
        index,
        run.seed,
        controller,
        view.frame_interval,
    )?;
    let (outcome, steps) = (film.trace.outcome, film.trace.steps());
    let camera = Camera::new(view.style().view, &film, view.size);
    let heading = format!("{} in footstep3d, scenario {index}", loaded.label);
    match picture {
        Picture::Gif => draw_film_gif(&film, &camera, &heading, out)?,
        Picture::Glb => viz::gltf::write_glb(&film, out)?,
        _ => {
            let frame = view.frame.unwrap_or(film.frames.len() - 1);
            draw_film_frame(&film, frame, &camera, &heading, out)?;
        }
    }
    Ok((outcome, steps))
}

/// Renders the episode and says where the figure went.
pub fn run(args: &Args, out: &mut dyn Write) -> anyhow::Result<()> {
    let run = &args.run;
    let set = run.scenario_set()?;
    if args.index >= set.scenarios.len() {
        bail!(
            "--index {}: the set has {} scenarios (0 to {})",
            args.index,
            set.scenarios.len(),
            set.scenarios.len().saturating_sub(1)
        );
    }
    let mut loaded = run.load(&set)?;
    let view = (args.plan_step, &args.view);
    let (outcome, steps) = render_episode(run, &mut loaded, &set, args.index, view, &args.out)?;
    writeln!(
        out,
        "scenario {}: {} after {steps} steps; figure in {}",
        args.index,
        outcome.name(),
        args.out.display()
    )?;
    Ok(())
}
