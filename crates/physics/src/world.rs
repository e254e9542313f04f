//! A [`World`]: one robot on flat turf, with cylinder obstacles and a ball, stepped at a fixed dt.

use std::sync::Arc;

use nalgebra::{Vector2, Vector3};
use rapier3d::math::{Pose, Real, Rotation, Vector};
use rapier3d::prelude::*;
use serde::{Deserialize, Serialize};

use crate::PhysicsError;
use crate::convert::{iso, quat, vec3};
use crate::model::{ColliderKind, ModelConfig, NUM_JOINTS, RobotModel, STAND_POSE};
use crate::sensors::{FootContact, FusedAngles, Sensors};
use crate::servo::{ServoConfig, Servos};

mod snapshot;
pub use snapshot::WorldSnapshot;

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

/// Everything fixed for the life of a [`World`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WorldConfig {
    /// Robot model (which joints move, extra mass).
    pub model: ModelConfig,
    /// Joint simulation method.
    pub joint_solver: JointSolver,
    /// Time step (s). Default 8 ms, the reference Webots world's basic time step; a step costs
    /// about as much as one of 4 ms (the cost is per solver substep), so this doubles the
    /// real-time factor. 4 ms (same iterations) slips the feet less under sustained motion
    /// (3.5 vs 8.7 mm in 10 s of squats) — see the crate README.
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
    /// Joint angles of the standing pose that [`World::reset`] puts the robot in, in
    /// [`crate::JOINT_NAMES`] order (rad); also the angles of welded joints.
    pub stand_pose: [f64; NUM_JOINTS],
    /// The ball's properties (the ball is placed per reset through [`Scene::ball`]).
    pub ball: BallConfig,
    /// Fix the torso in space, [`HANG_HEIGHT`] above its standing pose (a test rig: the robot
    /// hangs with its feet off the ground). Default false: a free-floating robot.
    pub fixed_base: bool,
}

impl Default for WorldConfig {
    fn default() -> Self {
        Self {
            model: ModelConfig::default(),
            joint_solver: JointSolver::Multibody,
            dt: 0.008,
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
    fn validate(&self) -> Result<(), PhysicsError> {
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
    fn validate(&self) -> Result<(), PhysicsError> {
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

/// Whether a planar position is finite and within [`MAX_PLACEMENT`].
fn on_the_plane(p: &Vector2<f64>) -> bool {
    p.iter().all(|c| c.is_finite()) && p.norm() <= MAX_PLACEMENT
}

/// Collision groups: robot parts never collide with each other.
const ROBOT: Group = Group::GROUP_1;
const GROUND: Group = Group::GROUP_2;
const OBSTACLE: Group = Group::GROUP_3;
const BALL: Group = Group::GROUP_4;

fn groups(member: Group, filter: Group) -> InteractionGroups {
    InteractionGroups::new(member, filter, InteractionTestMode::And)
}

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
            servos,
            time: 0.0,
            blown_up: None,
        };
        world.reset(Vector2::zeros(), 0.0, &Scene::default())?;
        Ok(world)
    }

    /// Rebuilds the world: the robot in the standing pose with its cleats on the ground, the
    /// torso's heading `yaw` (rad) and its origin above `position` (m), at rest, servo targets =
    /// the standing pose; plus the scene's obstacles and ball. Time restarts at 0.
    pub fn reset(
        &mut self,
        position: Vector2<f64>,
        yaw: f64,
        scene: &Scene,
    ) -> Result<(), PhysicsError> {
        if !(on_the_plane(&position) && yaw.is_finite()) {
            return Err(PhysicsError::InvalidScene(format!(
                "robot start ({}, {}, yaw {yaw}): must be finite and within {} m of the origin",
                position.x, position.y, MAX_PLACEMENT
            )));
        }
        scene.validate()?;
        let mut physics = PhysicsWorld::new();
        physics.gravity = Vector::new(0.0, 0.0, -9.81);
        let p = &mut physics.integration_parameters;
        p.dt = self.config.dt as Real;
        p.num_solver_iterations = self.config.solver_iterations;
        p.num_internal_pgs_iterations = self.config.pgs_iterations;

        // Ground: the half-space z <= 0. Min friction rule: the turf decides.
        let ground_body = physics.bodies.insert(RigidBodyBuilder::fixed());
        let ground = physics.colliders.insert_with_parent(
            ColliderBuilder::new(SharedShape::halfspace(Vector::Z))
                .friction(self.config.ground_friction as Real)
                .friction_combine_rule(CoefficientCombineRule::Min)
                .collision_groups(groups(GROUND, ROBOT | BALL)),
            ground_body,
            &mut physics.bodies,
        );
        for o in &scene.obstacles {
            let body = physics.bodies.insert(
                RigidBodyBuilder::fixed()
                    .translation(Vector::new(
                        o.center.x as Real,
                        o.center.y as Real,
                        (o.height / 2.0) as Real,
                    ))
                    // rapier cylinders are y-up; turn them z-up.
                    .rotation(Vector::X * std::f32::consts::FRAC_PI_2),
            );
            physics.colliders.insert_with_parent(
                ColliderBuilder::cylinder((o.height / 2.0) as Real, o.radius as Real)
                    .collision_groups(groups(OBSTACLE, ROBOT | BALL)),
                body,
                &mut physics.bodies,
            );
        }
        let ball = scene.ball.map(|at| {
            let b = &self.config.ball;
            let body = physics.bodies.insert(
                RigidBodyBuilder::dynamic()
                    .translation(Vector::new(at.x as Real, at.y as Real, b.radius as Real))
                    .linear_damping(b.damping as Real)
                    .angular_damping(b.damping as Real)
                    .can_sleep(false),
            );
            physics.colliders.insert_with_parent(
                ColliderBuilder::ball(b.radius as Real)
                    .mass(b.mass as Real)
                    .friction(self.config.ground_friction as Real)
                    .restitution(b.restitution as Real)
                    .restitution_combine_rule(CoefficientCombineRule::Max)
                    .collision_groups(groups(BALL, ROBOT | GROUND | OBSTACLE | BALL)),
                body,
                &mut physics.bodies,
            );
            body
        });

        let lift = if self.config.fixed_base {
            HANG_HEIGHT
        } else {
            0.0
        };
        let root = Pose::from_parts(
            Vector::new(position.x as Real, position.y as Real, lift as Real),
            Rotation::from_rotation_z(yaw as Real),
        ) * self.stand_root;
        let poses = body_poses(&self.model, root, &self.config.stand_pose);
        let mut bodies = Vec::with_capacity(self.model.bodies.len());
        let mut foot_colliders = [Vec::new(), Vec::new()];
        for (i, (spec, pose)) in self.model.bodies.iter().zip(&poses).enumerate() {
            let builder = if i == 0 && self.config.fixed_base {
                RigidBodyBuilder::fixed()
            } else {
                RigidBodyBuilder::dynamic()
            };
            let body = physics.bodies.insert(
                builder
                    .pose(*pose)
                    .additional_mass_properties(spec.mass)
                    .can_sleep(false),
            );
            for c in &spec.colliders {
                let handle = physics.colliders.insert_with_parent(
                    ColliderBuilder::new(c.shape.clone())
                        .position(c.pose)
                        .density(0.0)
                        .friction(1.0)
                        .collision_groups(groups(ROBOT, GROUND | OBSTACLE | BALL)),
                    body,
                    &mut physics.bodies,
                );
                if let Some(foot) = self.model.feet.iter().position(|&f| f == i) {
                    foot_colliders[foot].push(handle);
                }
            }
            // rapier sums the mass properties lazily on the first step; do it now so the
            // mass reads right before stepping.
            physics.bodies[body].recompute_mass_properties_from_colliders(&physics.colliders);
            bodies.push(body);
        }

        let mut multibody_handles = Vec::new();
        let mut impulse_handles = Vec::new();
        for j in &self.model.joints {
            let basis = Pose::from_rotation(Rotation::from_rotation_arc(Vector::X, j.axis));
            let joint = GenericJointBuilder::new(JointAxesMask::LOCKED_REVOLUTE_AXES)
                .local_frame1(j.origin * basis)
                .local_frame2(basis)
                .contacts_enabled(false)
                .limits(JointAxis::AngX, [j.limits[0] as Real, j.limits[1] as Real])
                .motor_model(JointAxis::AngX, MotorModel::ForceBased)
                .motor_max_force(JointAxis::AngX, j.effort as Real)
                .build();
            let (parent, child) = (bodies[j.parent], bodies[j.child]);
            match self.config.joint_solver {
                JointSolver::Multibody => {
                    let handle = physics
                        .multibody_joints
                        .insert(parent, child, joint, true)
                        .ok_or_else(|| {
                            PhysicsError::Urdf(format!(
                                "joint {} closes a kinematic loop",
                                crate::JOINT_NAMES[j.index]
                            ))
                        })?;
                    multibody_handles.push(handle);
                }
                JointSolver::Impulse => {
                    impulse_handles.push(physics.impulse_joints.insert(parent, child, joint, true));
                }
            }
        }
        let joints = match self.config.joint_solver {
            JointSolver::Multibody => {
                init_multibody(
                    &mut physics,
                    &multibody_handles,
                    &self.model,
                    &self.config.stand_pose,
                )?;
                JointHandles::Multibody(multibody_handles)
            }
            JointSolver::Impulse => JointHandles::Impulse(impulse_handles),
        };

        self.physics = physics;
        self.bodies = bodies;
        self.joints = joints;
        self.foot_colliders = foot_colliders;
        self.ground = ground;
        self.ball = ball;
        self.servos.reset(&self.config.stand_pose);
        self.time = 0.0;
        self.blown_up = None;
        Ok(())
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
        let stepped = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| physics.step()));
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
        let w = vec3(torso.angvel());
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
            base_linear_velocity: vec3(torso.velocity_at_point(torso.translation())),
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

/// Multibody joints start at angle 0: sets the standing angles and the URDF damping in
/// generalised coordinates, then places the links by forward kinematics.
fn init_multibody(
    physics: &mut PhysicsWorld,
    handles: &[MultibodyJointHandle],
    model: &RobotModel,
    stand: &[f64; NUM_JOINTS],
) -> Result<(), PhysicsError> {
    let lost = || PhysicsError::Urdf("rapier lost a multibody joint".to_string());
    let link_ids = handles
        .iter()
        .map(|&h| {
            physics
                .multibody_joints
                .get(h)
                .map(|(_, id)| id)
                .ok_or_else(lost)
        })
        .collect::<Result<Vec<_>, _>>()?;
    let Some(&first) = handles.first() else {
        return Ok(());
    };
    let (mb, _) = physics.multibody_joints.get_mut(first).ok_or_else(lost)?;
    let mut disp = vec![0.0; mb.ndofs()];
    for (j, id) in model.joints.iter().zip(link_ids) {
        let dof = mb.link(id).ok_or_else(lost)?.assembly_id();
        disp[dof] = stand[j.index] as Real;
        mb.damping_mut()[dof] = j.damping as Real;
    }
    mb.set_self_contacts_enabled(false);
    mb.apply_displacements(&disp);
    mb.forward_kinematics(&physics.bodies, true);
    mb.update_rigid_bodies(&mut physics.bodies, true);
    Ok(())
}

/// World poses of all bodies for a torso pose and joint angles (URDF convention:
/// child = parent * origin * R(axis, q)).
fn body_poses(model: &RobotModel, root: Pose, q: &[f64; NUM_JOINTS]) -> Vec<Pose> {
    let mut poses = vec![Pose::IDENTITY; model.bodies.len()];
    poses[0] = root;
    for j in &model.joints {
        let rot = Rotation::from_axis_angle(j.axis, q[j.index] as Real);
        poses[j.child] = poses[j.parent] * j.origin * Pose::from_rotation(rot);
    }
    poses
}

/// The torso pose that puts the robot, at joint angles `q`, with both soles level, its heading
/// along +x, its planar origin under the torso and its lowest cleat on the ground (z = 0).
fn standing_root(model: &RobotModel, q: &[f64; NUM_JOINTS]) -> Pose {
    let poses = body_poses(model, Pose::IDENTITY, q);
    let sole_up = |k: usize| (poses[model.feet[k]] * model.soles[k]).rotation * Vector::Z;
    let up = (sole_up(0) + sole_up(1)).normalize();
    let level = Rotation::from_rotation_arc(up, Vector::Z);
    let heading = level * Vector::X;
    let unyaw = Rotation::from_rotation_z(-heading.y.atan2(heading.x));
    let rotation = unyaw * level;
    let poses = body_poses(model, Pose::from_rotation(rotation), q);
    let lowest = model
        .bodies
        .iter()
        .zip(&poses)
        .flat_map(|(b, pose)| {
            b.colliders
                .iter()
                .filter(|c| c.kind == ColliderKind::Cleat)
                .map(move |c| {
                    let radius = c.shape.as_ball().map_or(0.0, |b| b.radius);
                    (*pose * c.pose).translation.z - radius
                })
        })
        .fold(Real::INFINITY, Real::min);
    Pose::from_parts(Vector::new(0.0, 0.0, -lowest), rotation)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Sets the torso's generalised linear velocity (multibody root dofs 0..3) to `v` along x.
    fn kick(world: &mut World, v: Real) {
        let JointHandles::Multibody(handles) = &world.joints else {
            panic!("default world uses multibody joints");
        };
        let (mb, _) = world.physics.multibody_joints.get_mut(handles[0]).unwrap();
        mb.generalized_velocity_mut()[0] = v;
    }

    #[test]
    fn absurd_or_non_finite_states_are_reported_and_reset_clears_them() {
        let mut world = World::new(WorldConfig::default()).unwrap();
        assert_eq!(world.step(), StepOutcome::Ok);
        kick(&mut world, 500.0);
        let StepOutcome::BlownUp(b) = world.step() else {
            panic!("500 m/s went unnoticed");
        };
        assert!(b.reason.contains("speed"), "{b:?}");
        // The world stays blown up until a reset.
        assert!(matches!(world.step(), StepOutcome::BlownUp(_)));
        assert!(world.blown_up().is_some());
        world
            .reset(Vector2::zeros(), 0.0, &Scene::default())
            .unwrap();
        assert_eq!(world.step(), StepOutcome::Ok);

        kick(&mut world, Real::NAN);
        let StepOutcome::BlownUp(b) = world.step() else {
            panic!("NaN went unnoticed");
        };
        assert!(b.reason.contains("non-finite"), "{b:?}");
    }
}
