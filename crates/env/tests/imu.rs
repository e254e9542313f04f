//! The IMU observation option of footstep3d: appended after the task's values, which it leaves
//! as they were; it reads the simulated torso and feet, shows a fall coming, and its noise is
//! seeded.

use env::footstep3d::imu::{IMU_DIM, ImuOptions};
use env::footstep3d::robot::FALL_THRESHOLD;
use env::{
    Env, EnvConfig, EnvName, Footstep3d, Footstep3dConfig, Footstep3dOptions, Outcome, Pushes,
    Scenario, ScenarioEnv,
};
use walk::Pose2;

fn config(imu: ImuOptions) -> Footstep3dConfig {
    let mut config = Footstep3dConfig::new(false, false);
    config.options.imu = imu;
    config
}

const ON: ImuOptions = ImuOptions {
    observe: true,
    angle_noise: 0.0,
    gyro_noise: 0.0,
};

/// Observations of three double steps towards a goal 1 m ahead.
fn observations(config: Footstep3dConfig, seed: u64) -> Vec<Vec<f32>> {
    let mut env = Footstep3d::new(config).unwrap();
    let mut obs = vec![0.0; env.spec().observation.dim()];
    env.reset_to(Scenario::open(Pose2::new(1.0, 0.0, 0.0)), seed, &mut obs)
        .unwrap();
    let mut seen = vec![obs.clone()];
    for _ in 0..3 {
        env.step(&[0.3, 0.0, 0.0, 0.3, 0.0, 0.0], &mut obs).unwrap();
        let space = &env.spec().observation;
        let inside = |((v, l), h): ((&f32, &f32), &f32)| l <= v && v <= h;
        assert!(
            obs.iter().zip(&space.low).zip(&space.high).all(inside),
            "{obs:?}"
        );
        seen.push(obs.clone());
    }
    seen
}

#[test]
fn the_imu_values_follow_the_task_values_and_read_the_simulated_robot() {
    let plain = observations(config(ImuOptions::default()), 3);
    let with = observations(config(ON), 3);
    for (p, w) in plain.iter().zip(&with) {
        assert_eq!(w.len(), p.len() + IMU_DIM);
        assert_eq!(&w[..p.len()], &p[..], "the task's part changed");
    }
    // Standing at the start: both feet down, upright, hardly turning.
    let start = &with[0][plain[0].len()..];
    assert_eq!(&start[7..], &[1.0, 1.0], "{start:?}");
    assert!(start[..4].iter().all(|v| v.abs() < 0.2), "{start:?}");
    // After a step the values are the robot's own: roll and pitch from its sensors.
    let mut env = Footstep3d::new(config(ON)).unwrap();
    let mut obs = vec![0.0; env.spec().observation.dim()];
    env.reset_to(Scenario::open(Pose2::new(1.0, 0.0, 0.0)), 3, &mut obs)
        .unwrap();
    env.step(&[0.3, 0.0, 0.0, 0.3, 0.0, 0.0], &mut obs).unwrap();
    let fused = env.robot().world().sensors().fused;
    let imu = &obs[obs.len() - IMU_DIM..];
    assert_eq!(imu[0], (fused.roll / FALL_THRESHOLD) as f32);
    assert_eq!(imu[1], (fused.pitch / FALL_THRESHOLD) as f32);
    // The walk pitches the torso forward (about 0.1 rad) and the step's largest tilt is at
    // least the tilt at its end.
    assert!(imu[1] > 0.05, "{imu:?}");
    assert!(imu[2] >= imu[0].abs() && imu[3] >= imu[1].abs(), "{imu:?}");
}

#[test]
fn a_fall_shows_as_the_largest_tilt_of_its_step() {
    let mut config = config(ON);
    config.options.randomisation.pushes = Some(Pushes {
        probability: 1.0,
        impulse_ns: [100.0, 100.0],
        duration_s: 0.0,
    });
    let mut env = Footstep3d::new(config).unwrap();
    let mut obs = vec![0.0; env.spec().observation.dim()];
    env.reset_to(Scenario::open(Pose2::new(1.0, 0.0, 0.0)), 1, &mut obs)
        .unwrap();
    let t = env.step(&[0.0; 6], &mut obs).unwrap();
    assert_eq!(t.outcome, Some(Outcome::Fall), "{t:?}");
    let imu = &obs[obs.len() - IMU_DIM..];
    assert_eq!(
        imu[2].max(imu[3]),
        1.0,
        "a fall tilts past the threshold: {imu:?}"
    );
}

#[test]
fn imu_noise_is_seeded_and_leaves_the_task_values_alone() {
    let noisy = ImuOptions {
        angle_noise: 0.05,
        gyro_noise: 0.2,
        ..ON
    };
    let clean = observations(config(ON), 3);
    let a = observations(config(noisy), 3);
    assert_eq!(a, observations(config(noisy), 3), "same seed, same noise");
    assert_ne!(a, observations(config(noisy), 4));
    let task_dim = clean[0].len() - IMU_DIM;
    for (c, n) in clean.iter().zip(&a) {
        assert_eq!(&c[..task_dim], &n[..task_dim]);
        assert_ne!(c[task_dim], n[task_dim], "roll without noise");
        // Contacts carry no noise.
        assert_eq!(&c[task_dim + 7..], &n[task_dim + 7..]);
    }
}

#[test]
fn the_labels_name_every_value_and_bad_options_are_refused_by_name() {
    let mut env_config = EnvConfig::new(EnvName::Footstep3d, false, false).resolved();
    env_config.footstep3d = Some(Footstep3dOptions {
        imu: ON,
        ..Default::default()
    });
    let labels = env_config.observation_labels();
    let env = env_config.build().unwrap();
    assert_eq!(labels.len(), env.spec().observation.dim());
    assert_eq!(labels[labels.len() - IMU_DIM], "imu fused roll");

    for (imu, key) in [
        (
            ImuOptions {
                angle_noise: 1.0,
                ..ON
            },
            "env.footstep3d.imu.angle_noise = 1",
        ),
        (
            ImuOptions {
                gyro_noise: f64::NAN,
                ..ON
            },
            "env.footstep3d.imu.gyro_noise = NaN",
        ),
        (
            ImuOptions {
                angle_noise: 0.1,
                ..Default::default()
            },
            "observe = false",
        ),
    ] {
        let e = Footstep3d::new(config(imu)).err().unwrap().to_string();
        assert!(e.contains(key), "{e}");
    }
}
