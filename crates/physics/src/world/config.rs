//! What a [`World`](super::World) is built from: its fixed configuration (solver, time step,
//! servos, ground, ball) and an episode's scene (obstacles, ball position), with their checks.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use super::MAX_PLACEMENT;
use crate::PhysicsError;
use crate::model::{ModelConfig, NUM_JOINTS, STAND_POSE};
use crate::servo::ServoConfig;

/// How the robot's joints are simulated.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum JointSolver {
    /// Reduced-coordinate multibody (Featherstone-style) joints: exact joint constraints, stiff
    /// and stable servo tracking. The default; see the crate docs for the measurements.
    #[default]
    Multibody,
    /// Impulse (maximal-coordinate) joints: several times cheaper per step but needs ≤ 1 ms
    /// solver substeps to stay assembled under load. Kept for comparison.
    Impulse,
}

/// The ball (defaults: RoboCup KidSize ball of the HLVS simulation, NOTES-bitbots.md §e).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BallConfig {
    /// Radius (m).
    pub radius: f64,
    /// Mass (kg).
    pub mass: f64,
    /// Linear and angular velocity damping (1/s).
    pub damping: f64,
    /// Restitution (bounciness) against the ground.
    pub restitution: f64,
}

impl Default for BallConfig {
    fn default() -> Self {
        Self {
            radius: 0.07,
            mass: 0.205,
            damping: 0.77,
            restitution: 0.76,
        }
    }
}

/// Everything fixed for the life of a [`World`](super::World).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WorldConfig {
    /// Robot model (which joints move, extra mass).
    pub model: ModelConfig,
    /// Joint simulation method.
    pub joint_solver: JointSolver,
    /// Time step (s), also the walking engine's control period. Default 12 ms (6 ms substeps):
    /// a step costs about as much as one of 8 ms or 4 ms (the cost is per solver substep), so
    /// this is 1.5× the real-time factor of the reference Webots world's 8 ms, at the same
    /// footstep gap and walking drift (`docs/footstep3d.md`). 8 ms or 4 ms (same iterations)
    /// slip the feet less under sustained motion (5.6 and 3.0 vs 8.1 mm in 10 s of squats) —
    /// see the crate README.
    pub dt: f64,
    /// rapier solver iterations per step (= TGS substeps of `dt / iterations`). Default 2,
    /// i.e. 4 ms substeps.
    pub solver_iterations: usize,
    /// rapier internal PGS iterations per substep. Default 4: with 1 the feet creep over the
    /// ground by several centimetres in 10 s of standing (NOTES-rapier.md).
    pub pgs_iterations: usize,
    /// The servo model and its gains (default: Webots position control, P = 10).
    pub servo: ServoConfig,
    /// Friction coefficient between the ground and anything on it (turf: 0.5, the reference
    /// simulation's grass contact).
    pub ground_friction: f64,
    /// Joint angles of the standing pose that [`World::reset`](super::World::reset) puts the robot in, in
    /// [`crate::JOINT_NAMES`] order (rad); also the angles of welded joints.
    pub stand_pose: [f64; NUM_JOINTS],
    /// The ball's properties (the ball is placed per reset through [`Scene::ball`]).
    pub ball: BallConfig,
    /// Fix the torso in space, [`HANG_HEIGHT`](super::HANG_HEIGHT) above its standing pose (a test rig: the robot
    /// hangs with its feet off the ground). Default false: a free-floating robot.
    pub fixed_base: bool,
}

impl Default for WorldConfig {
    fn default() -> Self {
        Self {
            model: ModelConfig::default(),
            joint_solver: JointSolver::Multibody,
            dt: 0.012,
            solver_iterations: 2,
            pgs_iterations: 4,
            servo: ServoConfig::default(),
            ground_friction: 0.5,
            stand_pose: STAND_POSE,
            ball: BallConfig::default(),
            fixed_base: false,
        }
    }
}

impl WorldConfig {
    pub(super) fn validate(&self) -> Result<(), PhysicsError> {
        let bad = |field: &str, value: String, allowed: &str| {
            Err(PhysicsError::InvalidConfig(format!(
                "{field} = {value}: must be {allowed}"
            )))
        };
        if !(self.dt.is_finite() && self.dt > 0.0 && self.dt <= 0.05) {
            return bad("dt", self.dt.to_string(), "in (0, 0.05] s");
        }
        if !(1..=64).contains(&self.solver_iterations) {
            return bad(
                "solver_iterations",
                self.solver_iterations.to_string(),
                "in 1..=64",
            );
        }
        if !(1..=64).contains(&self.pgs_iterations) {
            return bad(
                "pgs_iterations",
                self.pgs_iterations.to_string(),
                "in 1..=64",
            );
        }
        if !(self.ground_friction.is_finite() && self.ground_friction >= 0.0) {
            return bad(
                "ground_friction",
                self.ground_friction.to_string(),
                "finite and >= 0",
            );
        }
        if let Some(i) = self.stand_pose.iter().position(|q| !q.is_finite()) {
            return bad(
                &format!("stand_pose[{i}] ({})", crate::JOINT_NAMES[i]),
                self.stand_pose[i].to_string(),
                "finite",
            );
        }
        let b = &self.ball;
        for (field, v, ok, allowed) in [
            ("ball.radius", b.radius, b.radius > 0.0, "> 0 m"),
            ("ball.mass", b.mass, b.mass > 0.0, "> 0 kg"),
            ("ball.damping", b.damping, b.damping >= 0.0, ">= 0"),
            (
                "ball.restitution",
                b.restitution,
                (0.0..=1.0).contains(&b.restitution),
                "in [0, 1]",
            ),
        ] {
            if !(v.is_finite() && ok) {
                return bad(field, v.to_string(), allowed);
            }
        }
        self.servo.validate()
    }
}

/// A fixed upright cylinder standing on the ground.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Obstacle {
    /// Centre of the base on the ground plane (m).
    pub center: Vector2<f64>,
    /// Radius (m).
    pub radius: f64,
    /// Height (m).
    pub height: f64,
}

/// What surrounds the robot in one episode.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Scene {
    /// Cylinder obstacles.
    pub obstacles: Vec<Obstacle>,
    /// Where the ball rests on the ground, if there is one.
    pub ball: Option<Vector2<f64>>,
}

impl Scene {
    pub(super) fn validate(&self) -> Result<(), PhysicsError> {
        for (i, o) in self.obstacles.iter().enumerate() {
            let ok = on_the_plane(&o.center)
                && o.radius.is_finite()
                && o.radius > 0.0
                && o.height.is_finite()
                && o.height > 0.0;
            if !ok {
                return Err(PhysicsError::InvalidScene(format!(
                    "obstacles[{i}] = {o:?}: centre must lie within {} m of the origin, radius \
                     and height must be finite and > 0",
                    MAX_PLACEMENT
                )));
            }
        }
        if let Some(b) = self.ball
            && !on_the_plane(&b)
        {
            return Err(PhysicsError::InvalidScene(format!(
                "ball = ({}, {}): must lie within {} m of the origin",
                b.x, b.y, MAX_PLACEMENT
            )));
        }
        Ok(())
    }
}

/// Whether a planar position is finite and within [`MAX_PLACEMENT`].
pub(super) fn on_the_plane(p: &Vector2<f64>) -> bool {
    p.iter().all(|c| c.is_finite()) && p.norm() <= MAX_PLACEMENT
}
