//! The footstep gap, bounded: on a fixed set of moderate actions, the simulated robot's feet
//! land within a stated distance and angle of where the 2D model puts them.
//!
//! Bounds from the measurement at the default physics (`cargo test -p env --test
//! footstep_gap -- --nocapture` prints it): 40 double steps of actions within ±0.4 of the
//! limits, no fall; position error mean 1.6 cm, largest 6.3 cm; yaw error std 0.10 rad,
//! largest 0.37 rad (turns land short). The bounds leave about a quarter on top.

use env::footstep3d::gap::{measure_actions, moderate_actions};

#[test]
fn moderate_footsteps_land_within_the_stated_bounds_of_the_2d_model() {
    let r = measure_actions(Default::default(), &moderate_actions(), 3).unwrap();
    println!("{}", r.markdown());
    assert_eq!(r.falls, 0, "{}", r.markdown());
    assert_eq!(r.single_steps, 80);
    let e = &r.clamped;
    assert!(e.position.max_abs < MAX_POSITION, "{}", r.markdown());
    assert!(e.position.mean < MEAN_POSITION, "{}", r.markdown());
    assert!(e.yaw.max_abs < MAX_YAW, "{}", r.markdown());
    assert!(e.yaw.std < STD_YAW, "{}", r.markdown());
}

/// Largest distance between a landed and a predicted foot [m].
const MAX_POSITION: f64 = 0.08;
/// Mean of that distance [m].
const MEAN_POSITION: f64 = 0.02;
/// Largest yaw error [rad].
const MAX_YAW: f64 = 0.45;
/// Standard deviation of the yaw error [rad].
const STD_YAW: f64 = 0.13;
