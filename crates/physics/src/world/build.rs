//! Building the simulation on [`World::reset`]: ground, obstacles, ball and the robot's bodies,
//! colliders and joints, placed in the standing pose by forward kinematics.

use nalgebra::Vector2;
use rapier3d::math::{Pose, Real, Rotation, Vector};
use rapier3d::prelude::*;

use super::config::on_the_plane;
use super::contacts::StartOverlaps;
use super::{HANG_HEIGHT, JointHandles, JointSolver, MAX_PLACEMENT, Scene, World};
use crate::PhysicsError;
use crate::model::{ColliderKind, NUM_JOINTS, RobotModel};

/// Collision groups: robot parts never collide with each other.
pub(super) const ROBOT: Group = Group::GROUP_1;
const GROUND: Group = Group::GROUP_2;
pub(super) const OBSTACLE: Group = Group::GROUP_3;
const BALL: Group = Group::GROUP_4;

fn groups(member: Group, filter: Group) -> InteractionGroups {
    InteractionGroups::new(member, filter, InteractionTestMode::And)
}
impl World {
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
        let mut obstacles = Vec::with_capacity(scene.obstacles.len());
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
            obstacles.push(
                physics.colliders.insert_with_parent(
                    ColliderBuilder::cylinder((o.height / 2.0) as Real, o.radius as Real)
                        .collision_groups(groups(OBSTACLE, ROBOT | BALL)),
                    body,
                    &mut physics.bodies,
                ),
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

        let others = physics
            .colliders
            .iter()
            .filter(|(_, c)| c.collision_groups().memberships.intersects(ROBOT | BALL))
            .map(|(h, _)| h)
            .collect::<Vec<_>>();
        self.start_overlaps = StartOverlaps::find(&mut physics.colliders, &obstacles, &others);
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
pub(super) fn standing_root(model: &RobotModel, q: &[f64; NUM_JOINTS]) -> Pose {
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
