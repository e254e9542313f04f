//! The figures of an evaluation suite's report (`cli report`): goals coloured by each
//! approach's time (thesis Figures 6.3, 6.5), chosen episodes side by side (Figure 6.4) and
//! the policies' learning curves (Figure 6.8), each a PNG in one directory with its caption.

use crate::episode::{EpisodeTrace, draw_episode_grid};
use crate::goals::{GoalPanel, GoalResult, draw_goal_times};
use crate::learning::{RunCurves, draw_learning_curves};
use crate::{PlotError, Result};
use env::evaluation::suite::{Approach, Evaluation, Suite, SuiteSet};
use std::path::Path;

/// A figure written into the report's directory.
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    /// The file name, relative to the directory.
    pub file: String,
    /// What it shows, in a sentence.
    pub caption: String,
}

/// The figure name's part for a set and noise setting: `set` or `set-noise`.
fn kind_name(set: &SuiteSet, noise: bool) -> String {
    format!("{}{}", set.name, if noise { "-noise" } else { "" })
}

/// `goals-*.png`: per set and noise setting, the goals coloured by each approach's time.
pub fn goal_figures(suite: &Suite, evaluations: &[Evaluation], dir: &Path) -> Result<Vec<Figure>> {
    let mut figures = Vec::new();
    for (s, set) in suite.sets.iter().enumerate() {
        for &noise in &suite.noise {
            let panels: Vec<GoalPanel> = evaluations
                .iter()
                .filter(|e| e.set == s && e.noise == noise)
                .map(|e| GoalPanel {
                    title: format!("{} in {}", suite.approaches[e.approach].label, e.env),
                    goals: e
                        .results
                        .iter()
                        .map(|r| GoalResult {
                            goal: set.set.scenarios[r.scenario].goal,
                            outcome: r.outcome,
                            time: r.time,
                        })
                        .collect(),
                })
                .collect();
            let file = format!("goals-{}.png", kind_name(set, noise));
            let caption = format!(
                "Time to reach each goal of {}{} (log scale); red: fall, black: timeout, cyan: \
                 collision",
                set.path.display(),
                if noise { ", with noise" } else { "" }
            );
            draw_goal_times(&panels, &caption, &dir.join(&file))?;
            figures.push(Figure { file, caption });
        }
    }
    Ok(figures)
}

/// `paths-*.png`: per set and scenario of `indices`, every approach's episode (columns) for
/// each noise setting of the suite (rows), run again to record it.
pub fn path_figures(
    suite: &mut Suite,
    evaluations: &[Evaluation],
    indices: &[usize],
    dir: &Path,
) -> Result<Vec<Figure>> {
    let rows_caption = match suite.noise.as_slice() {
        [false, true] => "without, with noise",
        [true] => "with noise",
        _ => "without noise",
    };
    let mut figures = Vec::new();
    for s in 0..suite.sets.len() {
        for &index in indices {
            let mut rows = Vec::new();
            for noise in suite.noise.clone() {
                let mut row = Vec::new();
                for e in evaluations
                    .iter()
                    .filter(|e| e.set == s && e.noise == noise)
                {
                    let trace = suite
                        .trace(e, index)
                        .map_err(|e| PlotError::Input(e.to_string()))?;
                    let title = format!(
                        "{} in {}{}: {} after {} steps",
                        suite.approaches[e.approach].label,
                        e.env,
                        if noise { ", noise" } else { "" },
                        trace.outcome.name(),
                        trace.steps()
                    );
                    let scenario = suite.sets[s].set.scenarios[index].clone();
                    row.push(EpisodeTrace::new(scenario, trace, title));
                }
                rows.push(row);
            }
            let set = &suite.sets[s];
            let file = format!("paths-{}-{index}.png", set.name);
            let caption = format!(
                "Paths to goal {index} of {} (rows: {rows_caption})",
                set.path.display(),
            );
            draw_episode_grid(&rows, &caption, &dir.join(&file))?;
            figures.push(Figure { file, caption });
        }
    }
    Ok(figures)
}

/// `learning-*.png`: the learning curves of the approaches whose runs logged them, those
/// trained without obstacles and those with apart.
pub fn learning_figures(approaches: &[Approach], dir: &Path) -> Result<Vec<Figure>> {
    let mut figures = Vec::new();
    for (obstacles, name) in [(false, "no-obstacles"), (true, "obstacles")] {
        let runs = approaches
            .iter()
            .filter(|a| a.obstacles == Some(obstacles))
            .filter_map(|a| a.run_dir.as_ref().map(|d| RunCurves::read(d, &a.label)))
            .collect::<Result<Vec<_>>>()?;
        if runs.is_empty() {
            continue;
        }
        let file = format!("learning-{name}.png");
        let caption = format!(
            "Learning curves of the policies trained {} obstacles",
            if obstacles { "with" } else { "without" }
        );
        draw_learning_curves(&runs, &dir.join(&file))?;
        figures.push(Figure { file, caption });
    }
    Ok(figures)
}

/// How [`failure_pictures`] draws footstep3d episodes.
#[derive(Clone, Copy, Debug)]
pub struct FilmStyle {
    /// The camera.
    pub view: crate::robot3d::View,
    /// Image size in pixels.
    pub size: (u32, u32),
    /// Simulated seconds between frames.
    pub frame_interval: f64,
}

/// Every episode of `evaluations` that did not succeed, run again and drawn into `dir`: the
/// top view (PNG) in footstep2d, the 3D animation (GIF) in footstep3d, named after the
/// approach, set, environment, noise, scenario and outcome. Returns the files.
pub fn failure_pictures(
    suite: &mut Suite,
    evaluations: &[Evaluation],
    style: FilmStyle,
    dir: &Path,
) -> Result<Vec<std::path::PathBuf>> {
    let slug = |text: &str| -> String {
        let s: String = text
            .chars()
            .map(|c| if c.is_alphanumeric() { c } else { '-' })
            .collect();
        s.split('-')
            .filter(|p| !p.is_empty())
            .collect::<Vec<_>>()
            .join("-")
    };
    let input = |e: env::EnvError| PlotError::Input(e.to_string());
    let mut files = Vec::new();
    for e in evaluations {
        let failed = e
            .results
            .iter()
            .filter(|r| r.outcome != env::Outcome::Success);
        for r in failed {
            let label = &suite.approaches[e.approach].label;
            let title = format!("{label} in {}: {}", e.env, r.outcome.name());
            let noise = if e.noise { "-noise" } else { "" };
            let stem = format!(
                "{}-{}-{}{noise}-scenario-{}-{}",
                slug(label),
                suite.sets[e.set].name,
                e.env,
                r.scenario,
                r.outcome.name()
            );
            let file = if e.env == env::EnvName::Footstep3d {
                let film = suite
                    .film(e, r.scenario, style.frame_interval)
                    .map_err(input)?;
                let camera = crate::robot3d::Camera::new(style.view, &film, style.size);
                let file = dir.join(format!("{stem}.gif"));
                crate::robot3d::draw_film_gif(&film, &camera, &title, &file)?;
                file
            } else {
                let trace = suite.trace(e, r.scenario).map_err(input)?;
                let scenario = suite.sets[e.set].set.scenarios[r.scenario].clone();
                let file = dir.join(format!("{stem}.png"));
                crate::episode::draw_episode(&EpisodeTrace::new(scenario, trace, title), &file)?;
                file
            };
            files.push(file);
        }
    }
    Ok(files)
}
