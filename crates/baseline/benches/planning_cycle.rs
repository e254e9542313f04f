//! One planning cycle of the baseline (global plan + local command) on scenarios with
//! obstacles, and the costmap build done once per episode. Run with `cargo bench -p baseline`.
//!
//! Cycles are planned from the start (`planning_cycle/*`) and from half-way to the goal, facing
//! it (`planning_cycle_midway/*`), on the maps of 20 scenarios taken in turn. Before measuring,
//! the bench prints the mean number of nodes the search expands per cycle and how many cycles
//! have no path: figures that, unlike the times, do not depend on the machine's load.

use baseline::{BaselineParams, CarrotPlanner, Costmap, Planner};
use criterion::{Criterion, criterion_group, criterion_main};
use env::{Scenario, ScenarioSet};
use std::hint::black_box;
use walk::Pose2;

/// Where a case's cycles plan from.
#[derive(Clone, Copy)]
enum From {
    /// The episode's start pose.
    Start,
    /// Half-way along the straight line to the goal, facing it.
    Midway,
}

impl From {
    fn pose(self, scenario: &Scenario) -> Pose2 {
        match self {
            From::Start => Scenario::START,
            From::Midway => {
                let (x, y) = (0.5 * scenario.goal.x, 0.5 * scenario.goal.y);
                Pose2::new(x, y, y.atan2(x))
            }
        }
    }
}

/// One cycle from `pose`: the global plan (a straight line if there is none, as the
/// controller does), densified, and the carrot planner's command.
fn cycle_once(
    planner: &mut Planner,
    local: &mut CarrotPlanner,
    params: &BaselineParams,
    map: &Costmap,
    pose: &Pose2,
    goal: &Pose2,
) -> (walk::Velocity, bool) {
    let (from, to) = ((pose.x, pose.y), (goal.x, goal.y));
    let planned = planner.plan(map, &params.planner, from, to);
    let found = planned.is_some();
    let path = planned.unwrap_or_else(|| vec![from, to]);
    let dense = nav::densify(&path, map.resolution());
    (local.command(pose, &dense, goal).velocity, found)
}

fn cycle(c: &mut Criterion) {
    let set = ScenarioSet::generate(20, 7, true);
    for (name, params) in [
        ("tuned", BaselineParams::tuned()),
        ("reference", BaselineParams::reference()),
    ] {
        let maps: Vec<Costmap> = set
            .scenarios
            .iter()
            .map(|s| {
                let centre = (0.5 * s.goal.x, 0.5 * s.goal.y);
                Costmap::build(&params.costmap, centre, s.circles())
            })
            .collect();
        let mut planner = Planner::new();
        let mut local = CarrotPlanner::new(params.local);
        for (case, from) in [
            ("planning_cycle", From::Start),
            ("planning_cycle_midway", From::Midway),
        ] {
            let (mut expanded, mut unplanned) = (0, 0);
            for (s, map) in set.scenarios.iter().zip(&maps) {
                let pose = from.pose(s);
                let (_, found) = cycle_once(&mut planner, &mut local, &params, map, &pose, &s.goal);
                expanded += planner.expanded;
                unplanned += usize::from(!found);
            }
            println!(
                "{case}/{name}: {:.0} nodes expanded per cycle (mean over {} maps), {unplanned} \
                 without a path",
                expanded as f64 / maps.len() as f64,
                maps.len()
            );
            let mut k = 0;
            c.bench_function(&format!("{case}/{name}"), |b| {
                b.iter(|| {
                    let (s, map) = (&set.scenarios[k], &maps[k]);
                    k = (k + 1) % maps.len();
                    let pose = from.pose(s);
                    black_box(cycle_once(
                        &mut planner,
                        &mut local,
                        &params,
                        map,
                        &pose,
                        &s.goal,
                    ))
                })
            });
        }
        let mut k = 0;
        c.bench_function(&format!("costmap_build/{name}"), |b| {
            b.iter(|| {
                let s = &set.scenarios[k];
                k = (k + 1) % maps.len();
                black_box(Costmap::build(&params.costmap, (0.0, 0.0), s.circles()))
            })
        });
    }
}

criterion_group!(benches, cycle);
criterion_main!(benches);
