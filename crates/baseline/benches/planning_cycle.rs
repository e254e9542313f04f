//! One planning cycle of the baseline (global plan + local command) on scenarios with
//! obstacles, and the costmap build done once per episode. Run with `cargo bench -p baseline`.

use baseline::{BaselineParams, CarrotPlanner, Costmap, Planner};
use criterion::{Criterion, criterion_group, criterion_main};
use env::{Scenario, ScenarioSet};
use std::hint::black_box;
use walk::Pose2;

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
        let mut k = 0;
        c.bench_function(&format!("planning_cycle/{name}"), |b| {
            b.iter(|| {
                let (s, map) = (&set.scenarios[k], &maps[k]);
                k = (k + 1) % maps.len();
                let start = Scenario::START;
                let path = planner
                    .plan(
                        map,
                        &params.planner,
                        (start.x, start.y),
                        (s.goal.x, s.goal.y),
                    )
                    .unwrap_or_else(|| vec![(start.x, start.y), (s.goal.x, s.goal.y)]);
                let dense = baseline::planner::densify(&path, map.resolution());
                black_box(local.command(&Pose2::IDENTITY, &dense, &s.goal))
            })
        });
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
