//! Measures stability and cost of the simulation settings (the numbers in the crate README).
//!
//! `cargo run --release -p physics --example measure -- [stand|squat|stomp|step|rtf] [mb|imp] [12|20] DT_MS ITERS PGS [webots|KP [EXTRA_KG]]`
//!
//! `webots` (default) is Webots' position control (`webots:G` with velocity gain G); a number is the stiff PD servo's kp (kd = kp/50).
//!
//! Prints one line: scenario, settings, whether the robot stayed up (fused tilt < 0.5 rad), torso
//! drift and height change from 1 s to the end, sole slip, maximum tilt and the wall-clock time
//! per step.

use std::time::Instant;

use nalgebra::Vector2;
use physics::{
    JointSolver, ModelConfig, ModelVariant, STAND_POSE, Scene, ServoConfig, StepOutcome, World,
    WorldConfig,
};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arg = |i: usize, default: &str| args.get(i).cloned().unwrap_or_else(|| default.to_string());
    let scenario = arg(0, "stand");
    let solver = match arg(1, "mb").as_str() {
        "imp" => JointSolver::Impulse,
        _ => JointSolver::Multibody,
    };
    let variant = match arg(2, "12").as_str() {
        "20" => ModelVariant::Full20,
        _ => ModelVariant::Legs12,
    };
    let dt: f64 = arg(3, "8").parse::<f64>()? / 1000.0;
    let iters: usize = arg(4, "2").parse()?;
    let pgs: usize = arg(5, "4").parse()?;
    let servo = match arg(6, "webots").as_str() {
        "webots" => ServoConfig::webots(),
        g if g.starts_with("webots:") => ServoConfig::Webots {
            p_gain: 10.0,
            velocity_gain: g["webots:".len()..].parse()?,
        },
        kp => {
            let kp: f64 = kp.parse()?;
            ServoConfig::Pd {
                kp,
                kd: kp / 50.0,
                limit_velocity: true,
            }
        }
    };
    let extra_mass_kg: f64 = arg(7, "0").parse()?;
    let config = WorldConfig {
        model: ModelConfig {
            variant,
            extra_mass_kg,
        },
        joint_solver: solver,
        dt,
        solver_iterations: iters,
        pgs_iterations: pgs,
        servo,
        ..WorldConfig::default()
    };
    if scenario == "step" {
        return servo_step(config);
    }
    if scenario == "rtf" {
        // What `cli bench physics` reports: 1 world on 1 thread, 8 worlds on 2 threads.
        for (worlds, threads) in [(1, 1), (8, 2)] {
            let r = physics::bench::real_time_factor(&config, worlds, threads, 5.0)?;
            println!(
                "rtf {variant:?} dt {:.0}ms it {iters}: {worlds} worlds / {threads} threads: \
                 {:.1}x real time, {:.0} us per world step",
                dt * 1000.0,
                r.real_time_factor,
                r.micros_per_world_step
            );
        }
        return Ok(());
    }
    let mut world = World::new(config)?;
    world.reset(Vector2::zeros(), 0.0, &Scene::default())?;
    let s0 = world.sensors();
    let duration = 10.0;
    let steps = (duration / dt).round() as usize;
    let mut at_1s = s0.clone();
    let mut max_tilt: f64 = 0.0;
    let mut outcome = StepOutcome::Ok;
    let start = Instant::now();
    for k in 0..steps {
        let t = k as f64 * dt;
        let mut q = STAND_POSE;
        let ramp = (t / 1.0).min(1.0);
        match scenario.as_str() {
            "squat" => {
                let a = 0.15 * ramp * (std::f64::consts::TAU * 2.0 * t).sin();
                squat(&mut q, 0, a);
                squat(&mut q, 6, -a);
            }
            "stomp" => {
                // Every 0.5 s, from 1 s on, lift one leg for 0.12 s (alternating) and put it
                // down again: foot impacts without any balance control.
                let cycle = (t / 0.5).floor() as usize;
                if t >= 1.0 && t - cycle as f64 * 0.5 < 0.12 {
                    if cycle.is_multiple_of(2) {
                        squat(&mut q, 0, 0.3);
                    } else {
                        squat(&mut q, 6, -0.3);
                    }
                }
            }
            _ => {}
        }
        world.set_targets(&q)?;
        outcome = world.step();
        if outcome != StepOutcome::Ok {
            break;
        }
        let s = world.sensors();
        max_tilt = max_tilt.max(s.fused.tilt());
        if k + 1 == (1.0 / dt).round() as usize {
            at_1s = s;
        }
    }
    let per_step = start.elapsed().as_secs_f64() / steps as f64;
    let s1 = world.sensors();
    let drift =
        (s1.base_pose.translation.vector.xy() - at_1s.base_pose.translation.vector.xy()).norm();
    let dz = s1.base_pose.translation.z - at_1s.base_pose.translation.z;
    let slip = (0..2)
        .map(|k| {
            (s1.sole_poses[k].translation.vector.xy() - s0.sole_poses[k].translation.vector.xy())
                .norm()
        })
        .fold(0.0, f64::max);
    println!(
        "{scenario} {solver:?} {variant:?} dt {:.0}ms it {iters} pgs {pgs} {:?}: up {} outcome {:?} t {:.2} drift {:.2}mm dz {:.2}mm slip {:.2}mm tilt_max {:.3} z0 {:.4} feet {:.1}N/{:.1}N {:.0}us/step",
        dt * 1000.0,
        world.config().servo,
        max_tilt < 0.5,
        matches!(outcome, StepOutcome::Ok),
        world.time(),
        drift * 1000.0,
        dz * 1000.0,
        slip * 1000.0,
        max_tilt,
        s0.base_pose.translation.z,
        s1.feet[0].normal_force,
        s1.feet[1].normal_force,
        per_step * 1e6
    );
    Ok(())
}

/// Bends one leg (first index `leg`) by `a`: hip pitch +a, knee +2a, ankle pitch −a, which
/// shortens the leg and keeps the foot parallel to the torso (right leg: pass −a).
fn squat(q: &mut [f64; 20], leg: usize, a: f64) {
    q[leg + 2] += a;
    q[leg + 3] += 2.0 * a;
    q[leg + 4] -= a;
}

/// Fixed-base servo step: LKnee (XH540, 12.9 N m, 3.87 rad/s) and LHipRoll (MX-106) jump by
/// +0.3 rad; prints the time until the angle stays within 0.01 rad of the target, the
/// overshoot and the error after 1 s.
fn servo_step(mut config: WorldConfig) -> Result<(), Box<dyn std::error::Error>> {
    config.fixed_base = true;
    let dt = config.dt;
    for joint in ["LKnee", "LHipRoll", "LAnklePitch"] {
        let mut world = World::new(config.clone())?;
        let i = physics::joint_index(joint)?;
        let target = STAND_POSE[i] + 0.3;
        world.set_target(i, target)?;
        let mut settled_at = None;
        let mut overshoot: f64 = 0.0;
        let steps = (1.0 / dt).round() as usize;
        for k in 0..steps {
            world.step();
            let q = world.sensors().joint_positions[i];
            overshoot = overshoot.max(q - target);
            if (q - target).abs() > 0.01 {
                settled_at = None;
            } else if settled_at.is_none() {
                settled_at = Some((k + 1) as f64 * dt);
            }
        }
        let err = world.sensors().joint_positions[i] - target;
        println!(
            "step {joint} {:?} dt {:.0}ms it {}: settled(0.01) at {:?} s, overshoot {overshoot:.4}, error at 1 s {err:.5}",
            config.servo,
            dt * 1000.0,
            config.solver_iterations,
            settled_at
        );
    }
    Ok(())
}
