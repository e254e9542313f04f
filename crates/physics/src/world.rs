//! A [`World`]: one robot on flat turf, with cylinder obstacles and a ball, stepped at a fixed dt.

use std::sync::Arc;

use nalgebra::{Vector2, Vector3};
use rapier3d::math::{Pose, Real, Vector};
use rapier3d::prelude::*;
use serde::{Deserialize, Serialize};

use crate::PhysicsError;
use crate::convert::{iso, quat, vec3};
use crate::model::{NUM_JOINTS, RobotModel};
use crate::sensors::{FootContact, FusedAngles, Sensors};
use crate::servo::Servos;
use build::standing_root;
use contacts::StartOverlaps;

mod build;
mod config;
mod contacts;
mod shapes;
mod snapshot;
#[cfg(test)]
mod tests;

pub use config::{BallConfig, JointSolver, Obstacle, Scene, WorldConfig};
pub use shapes::LinkBox;
pub use snapshot::WorldSnapshot;

/// Why a simulation was declared numerically broken.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BlowUp {
    /// Name of the body (URDF link of the body frame, or `ball`).
    pub body: String,
    /// What was wrong.
    pub reason: String,
}

/// The result of [`World::step`].
#[derive(Clone, Debug, PartialEq)]
pub enum StepOutcome {
    /// The step went through; the state is sane.
    Ok,
    /// The state became non-finite or absurd (see [`MAX_LINEAR_SPEED`], [`MAX_ANGULAR_SPEED`]).
    /// The world stays in this state; further steps do nothing until [`World::reset`].
    BlownUp(BlowUp),
}

/// How far above its standing height a [`WorldConfig::fixed_base`] robot hangs (m).
pub const HANG_HEIGHT: f64 = 0.1;

/// Body speed beyond which the simulation counts as blown up (m/s).
pub const MAX_LINEAR_SPEED: f64 = 100.0;
/// Body angular speed beyond which the simulation counts as blown up (rad/s).
pub const MAX_ANGULAR_SPEED: f64 = 1000.0;
/// Distance from the world origin beyond which the simulation counts as blown up (m).
pub const MAX_DISTANCE: f64 = 1.0e4;

/// How far from the world origin the robot, obstacles and ball may be placed (m). rapier
/// computes in f32, whose resolution is 8 µm at 100 m and grows with distance.
pub const MAX_PLACEMENT: f64 = 100.0;

#[derive(Serialize, Deserialize)]
enum JointHandles {
    Multibody(Vec<MultibodyJointHandle>),
    Impulse(Vec<ImpulseJointHandle>),
}

/// One simulated robot in its surroundings. Plain data: `Send`, so many worlds step in
/// parallel on rayon; the same config, resets and targets give bit-identical states.
///
/// ```
/// use nalgebra::Vector2;
/// use physics::{STAND_POSE, Scene, StepOutcome, World, WorldConfig};
///
/// let mut world = World::new(WorldConfig::default())?;
/// world.reset(Vector2::new(1.0, 0.5), 0.3, &Scene::default())?;
/// world.set_target_by_name("LKnee", STAND_POSE[3] + 0.1)?; // or set_target(3, ..)
/// assert_eq!(world.step_for(0.5), StepOutcome::Ok);
/// let s = world.sensors();
/// assert!((s.joint_positions[3] - (STAND_POSE[3] + 0.1)).abs() < 0.02);
/// assert!(s.fused.tilt() < 0.3 && s.feet.iter().all(|f| f.touching));
/// # Ok::<(), physics::PhysicsError>(())
/// ```
pub struct World {
    config: WorldConfig,
    model: Arc<RobotModel>,
    /// The torso pose at the stand pose, for a robot at the origin facing +x.
    stand_root: Pose,
    physics: PhysicsWorld,
    bodies: Vec<RigidBodyHandle>,
    joints: JointHandles,
    foot_colliders: [Vec<ColliderHandle>; 2],
    ground: ColliderHandle,
    ball: Option<RigidBodyHandle>,
    /// Robot parts (or the ball) passing through the obstacles they started inside.
    start_overlaps: StartOverlaps,
    servos: Servos,
    time: f64,
    blown_up: Option<BlowUp>,
}

impl World {
    /// Builds the robot model and a world with the robot standing at the origin facing +x.
    pub fn new(config: WorldConfig) -> Result<Self, PhysicsError> {
        config.validate()?;
        let model = Arc::new(RobotModel::build(&config.model, &config.stand_pose)?);
        let stand_root = standing_root(&model, &config.stand_pose);
        let servos = Servos::new(&config.servo, &model, &config.stand_pose);
        let mut world = Self {
            config,
            model,
            stand_root,
            physics: PhysicsWorld::new(),
            bodies: Vec::new(),
            joints: JointHandles::Multibody(Vec::new()),
            foot_colliders: [Vec::new(), Vec::new()],
            ground: ColliderHandle::invalid(),
            ball: None,
            start_overlaps: StartOverlaps::default(),
            servos,
            time: 0.0,
            blown_up: None,
        };
        world.reset(Vector2::zeros(), 0.0, &Scene::default())?;
        Ok(world)
    }

    /// Sets the servo target of one joint (index in [`crate::JOINT_NAMES`] order, rad). Targets
    /// are clamped to the joint limits; targets of welded joints are stored and ignored.
    pub fn set_target(&mut self, joint: usize, angle: f64) -> Result<(), PhysicsError> {
        self.servos.set_target(joint, angle)
    }

    /// Sets the servo target of the joint with this URDF name (rad).
    pub fn set_target_by_name(&mut self, joint: &str, angle: f64) -> Result<(), PhysicsError> {
        self.servos.set_target(crate::joint_index(joint)?, angle)
    }

    /// Sets all servo targets at once, in [`crate::JOINT_NAMES`] order (rad).
    pub fn set_targets(&mut self, angles: &[f64; NUM_JOINTS]) -> Result<(), PhysicsError> {
        for (i, &q) in angles.iter().enumerate() {
            self.servos.set_target(i, q)?;
        }
        Ok(())
    }

    /// The current servo targets, in [`crate::JOINT_NAMES`] order (rad).
    pub fn targets(&self) -> &[f64; NUM_JOINTS] {
        self.servos.targets()
    }

    /// Pushes the torso: a horizontal or any other `impulse` [N s] at its centre of mass,
    /// delivered as a constant force over the next [`World::step`] (a shove of one dt). Several
    /// pushes before a step add up. Fails on a non-finite impulse.
    pub fn push(&mut self, impulse: Vector3<f64>) -> Result<(), PhysicsError> {
        if !impulse.iter().all(|v| v.is_finite()) {
            return Err(PhysicsError::InvalidConfig(format!(
                "push impulse {impulse:?}: must be finite"
            )));
        }
        let force = impulse / self.config.dt;
        let torso = &mut self.physics.bodies[self.bodies[0]];
        torso.add_force(
            Vector::new(force.x as Real, force.y as Real, force.z as Real),
            true,
        );
        Ok(())
    }

    /// Advances the simulation by one [`WorldConfig::dt`].
    pub fn step(&mut self) -> StepOutcome {
        if let Some(b) = &self.blown_up {
            return StepOutcome::BlownUp(b.clone());
        }
        self.servos.advance(self.config.dt);
        self.write_motors();
        // rapier asserts on NaN inside its solver (e.g. clamping a joint target with NaN
        // bounds). A state that is already non-finite is broken for good, and the world is
        // rebuilt on reset, so turn that panic into the blow-up outcome.
        let physics = &mut self.physics;
        let stepped = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            physics.step_with_events(&self.start_overlaps, &())
        }));
        if stepped.is_ok() && !self.start_overlaps.is_empty() {
            self.start_overlaps
                .forget_separated(&self.physics.colliders);
        }
        // A push lasts one step. Only a pushed torso is touched: mutable access marks a body
        // as modified for rapier, which changes the next step's numbers.
        let torso = self.bodies[0];
        if self.physics.bodies[torso].user_force() != Vector::ZERO {
            self.physics.bodies[torso].reset_forces(false);
        }
        self.time += self.config.dt;
        let verdict = match stepped {
            Ok(()) => self.check_sanity(),
            Err(panic) => Some(BlowUp {
                body: "world".to_string(),
                reason: format!(
                    "non-finite state: rapier panicked: {}",
                    panic
                        .downcast_ref::<String>()
                        .map(String::as_str)
                        .or_else(|| panic.downcast_ref::<&str>().copied())
                        .unwrap_or("(no message)")
                ),
            }),
        };
        match verdict {
            Some(b) => {
                self.blown_up = Some(b.clone());
                StepOutcome::BlownUp(b)
            }
            None => StepOutcome::Ok,
        }
    }

    /// Steps until `seconds` of simulated time have passed (rounded to whole steps), stopping
    /// early on a blow-up.
    pub fn step_for(&mut self, seconds: f64) -> StepOutcome {
        let steps = (seconds / self.config.dt).round().max(0.0) as u64;
        for _ in 0..steps {
            if let outcome @ StepOutcome::BlownUp(_) = self.step() {
                return outcome;
            }
        }
        StepOutcome::Ok
    }

    fn write_motors(&mut self) {
        let (q, _) = self.joint_state();
        match &self.joints {
            JointHandles::Multibody(handles) => {
                for (j, &h) in self.model.joints.iter().zip(handles) {
                    // Multibody joints carry the URDF damping as dof damping.
                    let c = self.servos.command(j.index, q[j.index], j.damping);
                    if let Some((mb, id)) = self.physics.multibody_joints.get_mut(h)
                        && let Some(link) = mb.link_mut(id)
                    {
                        link.joint.data.set_motor(
                            JointAxis::AngX,
                            c.position as Real,
                            c.velocity as Real,
                            c.stiffness as Real,
                            c.damping as Real,
                        );
                    }
                }
            }
            JointHandles::Impulse(handles) => {
                for (j, &h) in self.model.joints.iter().zip(handles) {
                    let c = self.servos.command(j.index, q[j.index], 0.0);
                    if let Some(joint) = self.physics.impulse_joints.get_mut(h, false) {
                        joint.data.set_motor(
                            JointAxis::AngX,
                            c.position as Real,
                            c.velocity as Real,
                            c.stiffness as Real,
                            c.damping as Real,
                        );
                    }
                }
            }
        }
    }

    fn check_sanity(&self) -> Option<BlowUp> {
        let named = self
            .bodies
            .iter()
            .zip(&self.model.bodies)
            .map(|(h, spec)| (*h, spec.name.as_str()))
            .chain(self.ball.map(|h| (h, "ball")));
        if let JointHandles::Multibody(handles) = &self.joints {
            for &h in handles {
                if let Some((mb, _)) = self.physics.multibody_joints.get(h)
                    && !mb.generalized_velocity().iter().all(|v| v.is_finite())
                {
                    return Some(BlowUp {
                        body: "multibody".to_string(),
                        reason: "non-finite state: generalised velocities".to_string(),
                    });
                }
            }
        }
        let (v, w) = self.torso_velocity();
        if let Some(reason) = [
            (v.length(), MAX_LINEAR_SPEED, "speed", "m/s"),
            (w.length(), MAX_ANGULAR_SPEED, "angular speed", "rad/s"),
        ]
        .into_iter()
        .find_map(|(x, max, what, unit)| {
            let x = f64::from(x);
            (x.is_nan() || x > max).then(|| format!("{what} {x} {unit} > {max}"))
        }) {
            return Some(BlowUp {
                body: self.model.bodies[0].name.clone(),
                reason,
            });
        }
        for (h, name) in named {
            let rb = &self.physics.bodies[h];
            let (p, v, w) = (rb.translation(), rb.linvel(), rb.angvel());
            let blow = |reason: String| {
                Some(BlowUp {
                    body: name.to_string(),
                    reason,
                })
            };
            if !(p.is_finite() && v.is_finite() && w.is_finite() && rb.rotation().is_finite()) {
                return blow(format!(
                    "non-finite state: position {p:?}, velocity {v:?}, angular velocity {w:?}"
                ));
            }
            if f64::from(p.length()) > MAX_DISTANCE {
                return blow(format!("position {p:?} is beyond {MAX_DISTANCE} m"));
            }
            if f64::from(v.length()) > MAX_LINEAR_SPEED {
                return blow(format!("speed {} m/s > {MAX_LINEAR_SPEED}", v.length()));
            }
            if f64::from(w.length()) > MAX_ANGULAR_SPEED {
                return blow(format!(
                    "angular speed {} rad/s > {MAX_ANGULAR_SPEED}",
                    w.length()
                ));
            }
        }
        None
    }

    /// Simulated time since the last reset (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// The configuration this world was built with.
    pub fn config(&self) -> &WorldConfig {
        &self.config
    }

    /// Whether the last step blew up (and the world waits for a reset).
    pub fn blown_up(&self) -> Option<&BlowUp> {
        self.blown_up.as_ref()
    }

    /// Total mass of the simulated robot (kg), as rapier sees it.
    pub fn robot_mass(&self) -> f64 {
        self.bodies
            .iter()
            .map(|&h| f64::from(self.physics.bodies[h].mass()))
            .sum()
    }

    /// Number of rigid bodies of the robot.
    pub fn robot_body_count(&self) -> usize {
        self.bodies.len()
    }

    /// Indices (in [`crate::JOINT_NAMES`] order) of the joints that move in this model.
    pub fn moving_joints(&self) -> Vec<usize> {
        self.model.joints.iter().map(|j| j.index).collect()
    }

    /// Position of the ball's centre (m), if the scene has a ball.
    pub fn ball_position(&self) -> Option<Vector3<f64>> {
        self.ball
            .map(|h| vec3(self.physics.bodies[h].translation()))
    }

    /// Joint angles and velocities in [`crate::JOINT_NAMES`] order (welded joints: their weld
    /// angle and 0).
    fn joint_state(&self) -> ([f64; NUM_JOINTS], [f64; NUM_JOINTS]) {
        let mut q = self.config.stand_pose;
        let mut v = [0.0; NUM_JOINTS];
        match &self.joints {
            JointHandles::Multibody(handles) => {
                for (j, &h) in self.model.joints.iter().zip(handles) {
                    if let Some((mb, id)) = self.physics.multibody_joints.get(h)
                        && let Some(link) = mb.link(id)
                    {
                        // A revolute joint's free coordinate is AngX, spatial index 3.
                        q[j.index] = f64::from(link.joint.coords()[3]);
                        v[j.index] = f64::from(mb.joint_velocity(link)[0]);
                    }
                }
            }
            JointHandles::Impulse(handles) => {
                for (j, &h) in self.model.joints.iter().zip(handles) {
                    let Some(joint) = self.physics.impulse_joints.get(h) else {
                        continue;
                    };
                    let Some(rev) = joint.data.as_revolute() else {
                        continue;
                    };
                    let b1 = &self.physics.bodies[joint.body1()];
                    let b2 = &self.physics.bodies[joint.body2()];
                    q[j.index] = f64::from(rev.angle(b1.rotation(), b2.rotation()));
                    let axis = *b2.rotation() * (joint.data.local_frame2.rotation * Vector::X);
                    v[j.index] = f64::from((b2.angvel() - b1.angvel()).dot(axis));
                }
            }
        }
        (q, v)
    }

    /// Reads all sensors.
    pub fn sensors(&self) -> Sensors {
        let torso = &self.physics.bodies[self.bodies[0]];
        let base_pose = iso(torso.position());
        let imu = *torso.position() * self.model.imu;
        let imu_orientation = quat(imu.rotation);
        let (v_com, angvel) = self.torso_velocity();
        let w = vec3(angvel);
        let v_base = v_com + angvel.cross(torso.translation() - torso.center_of_mass());
        let sole = |k: usize| {
            iso(
                &(*self.physics.bodies[self.bodies[self.model.feet[k]]].position()
                    * self.model.soles[k]),
            )
        };
        let (joint_positions, joint_velocities) = self.joint_state();
        Sensors {
            time: self.time,
            base_pose,
            base_linear_velocity: vec3(v_base),
            base_angular_velocity: w,
            imu_orientation,
            imu_angular_velocity: imu_orientation.inverse_transform_vector(&w),
            fused: FusedAngles::from_orientation(&imu_orientation),
            sole_poses: [sole(0), sole(1)],
            feet: [self.foot_contact(0), self.foot_contact(1)],
            joint_positions,
            joint_velocities,
        }
    }

    /// The torso's linear velocity (of its centre of mass) and angular velocity, both in the
    /// world frame, at the end of the last step.
    ///
    /// rapier writes a multibody's velocities into its link bodies before the last substep of
    /// a step, not after it: a link body's own velocity lags by one substep, a whole step with
    /// one solver iteration. The multibody's generalised velocities are current; a free root's
    /// first six are its body's linear and angular velocity.
    fn torso_velocity(&self) -> (Vector, Vector) {
        let torso = &self.physics.bodies[self.bodies[0]];
        if let JointHandles::Multibody(handles) = &self.joints
            && let Some((mb, _)) = handles
                .first()
                .and_then(|&h| self.physics.multibody_joints.get(h))
            && mb.root().rigid_body_handle() == self.bodies[0]
            && mb.root().joint().ndofs() == 6
        {
            let v = mb.joint_velocity(mb.root());
            return (Vector::new(v[0], v[1], v[2]), Vector::new(v[3], v[4], v[5]));
        }
        (torso.linvel(), torso.angvel())
    }

    fn foot_contact(&self, foot: usize) -> FootContact {
        let mut touching = false;
        let mut impulse = 0.0;
        for &c in &self.foot_colliders[foot] {
            if let Some(pair) = self.physics.narrow_phase.contact_pair(c, self.ground)
                && pair.has_any_active_contact()
            {
                touching = true;
                impulse += f64::from(pair.total_impulse().z.abs());
            }
        }
        FootContact {
            touching,
            normal_force: impulse / self.config.dt,
        }
    }
}
