//! One control tick of the walking engine at 500 Hz: engine update plus both legs' IK.

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use walk::{Foot, LegKinematics, Velocity, WalkParams, Walker};

const DT: f64 = 0.002;

fn walking() -> Walker {
    let mut walker = Walker::new(WalkParams::default()).expect("default parameters are valid");
    walker
        .engine
        .set_velocity(Velocity::new(0.2, 0.05, 0.3))
        .expect("finite velocity");
    // Past the start movement and the first step.
    for _ in 0..600 {
        walker.tick(DT).expect("tick");
    }
    walker
}

fn control_tick(c: &mut Criterion) {
    let mut walker = walking();
    c.bench_function("tick (engine update + both IKs)", |b| {
        b.iter(|| black_box(walker.tick(black_box(DT)).expect("tick")))
    });
    let mut engine = walking().engine;
    c.bench_function("engine update", |b| {
        b.iter(|| black_box(engine.update(black_box(DT)).expect("update")))
    });
    let leg = LegKinematics::new(Foot::Left);
    let target = walking().engine.output().foot_in_trunk(Foot::Left);
    c.bench_function("left leg IK", |b| {
        b.iter(|| black_box(leg.inverse(black_box(&target)).expect("finite target")))
    });
}

criterion_group!(benches, control_tick);
criterion_main!(benches);
