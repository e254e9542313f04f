//! The Wolfgang-OP robot model, derived from the shipped URDF (`data/wolfgang.urdf`).
//!
//! The URDF has 48 links: 20 revolute joints, the rest are fixed frames (IMU, soles, toes,
//! cleats, camera). This module turns it into rigid bodies for rapier:
//!
//! - every link hanging from its parent by a fixed joint (or by a *welded* revolute joint, see
//!   [`ModelVariant::Legs12`]) is merged into its parent's body, so a body is a chain of links
//!   between two moving joints; its mass properties are the sum of its links' URDF inertials;
//! - each link's collision primitives are reduced to one box (their bounding box in the link
//!   frame), except the cleats, which keep their sphere (the robot stands on its four cleats per
//!   foot, as in the reference simulation);
//! - joints keep the URDF axis, limits, effort and velocity limits and damping.
//!
//! Joint angles follow the URDF convention: the child frame is `origin * R(axis, q)` in the
//! parent frame. The public joint order is [`JOINT_NAMES`]: left leg, right leg (hip to ankle),
//! left arm, right arm, head.

use std::collections::HashMap;

use rapier3d::math::{Pose, Real, Rotation, Vector};
use rapier3d::parry::mass_properties::MassProperties;
use rapier3d::prelude::SharedShape;
use rapier3d_urdf::urdf_rs;

use crate::PhysicsError;
use crate::convert::iso;
use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};

/// The shipped robot description (see `data/README.md` for its source and licence).
pub const WOLFGANG_URDF: &str = include_str!("../data/wolfgang.urdf");

/// Number of revolute joints of the Wolfgang-OP.
pub const NUM_JOINTS: usize = 20;

/// Number of leg joints; they come first in [`JOINT_NAMES`].
pub const NUM_LEG_JOINTS: usize = 12;

/// The URDF names of the 20 joints, in the order used by every joint array of this crate:
/// indices 0–5 left leg (hip yaw, hip roll, hip pitch, knee, ankle pitch, ankle roll), 6–11 the
/// right leg in the same order, 12–14 left arm (shoulder pitch, shoulder roll, elbow), 15–17 the
/// right arm, 18–19 head (pan, tilt).
pub const JOINT_NAMES: [&str; NUM_JOINTS] = [
    "LHipYaw",
    "LHipRoll",
    "LHipPitch",
    "LKnee",
    "LAnklePitch",
    "LAnkleRoll",
    "RHipYaw",
    "RHipRoll",
    "RHipPitch",
    "RKnee",
    "RAnklePitch",
    "RAnkleRoll",
    "LShoulderPitch",
    "LShoulderRoll",
    "LElbow",
    "RShoulderPitch",
    "RShoulderRoll",
    "RElbow",
    "HeadPan",
    "HeadTilt",
];

/// The standing pose in [`JOINT_NAMES`] order (rad).
///
/// Legs: what the walking engine's stand gives for the 2022 simulation walk parameters
/// (trunk height 0.3948 m, foot distance 0.1799 m, trunk pitch 0.1056 rad, trunk offsets
/// x 0.00886 m, y 0.0037 m), solved by numeric IK on this URDF (NOTES-bitbots.md, "Stand pose").
/// With level soles it puts the torso at pitch 0.1056 rad. Arms: the shoulder and elbow angles
/// of the reference simulation's `walkready_sim` animation (75.3°, 35.9°); head straight.
pub const STAND_POSE: [f64; NUM_JOINTS] = [
    -0.0061, 0.0579, 0.4363, 1.2197, -0.6274, 0.0582, // left leg
    0.0082, -0.0773, -0.4320, -1.2136, 0.6257, -0.0777, // right leg
    1.313868, -0.00035, 0.625957, // left arm
    -1.319282, 0.000342, -0.630129, // right arm
    0.0, 0.0, // head
];

/// The index of a joint in [`JOINT_NAMES`] order, from its URDF name.
pub fn joint_index(name: &str) -> Result<usize, PhysicsError> {
    JOINT_NAMES
        .iter()
        .position(|n| *n == name)
        .ok_or_else(|| PhysicsError::UnknownJoint(name.to_string()))
}

/// Which joints move in the simulation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum ModelVariant {
    /// The 12 leg joints move; arms and head are welded to the torso at their standing angles
    /// (they do not move while walking). About 2–3× cheaper to simulate than [`Self::Full20`].
    #[default]
    Legs12,
    /// All 20 joints move.
    Full20,
}

/// How to build the robot model (default: 12 moving joints, URDF mass).
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct ModelConfig {
    /// Which joints move.
    pub variant: ModelVariant,
    /// Mass added on top of the URDF's 6.117 kg, spread over all links in proportion to their
    /// mass (inertias scale alike); negative takes mass away, down to half the URDF's. The real
    /// robot with cables weighs 7.5 kg (thesis §3.2.1), i.e. an extra 1.383 kg; the default is 0
    /// (the URDF as published).
    pub extra_mass_kg: f64,
}

/// What a collider is for; decides its collision groups and whether it counts as foot contact.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum ColliderKind {
    /// A link's bounding box.
    Link,
    /// A cleat sphere under a foot.
    Cleat,
}

/// One collider of a body, in the body frame.
#[derive(Clone)]
pub(crate) struct ColliderSpec {
    /// The URDF link the collider belongs to.
    pub link: String,
    pub shape: SharedShape,
    pub pose: Pose,
    pub kind: ColliderKind,
}

/// One rigid body: a chain of URDF links rigidly attached to each other.
#[derive(Clone)]
pub(crate) struct BodySpec {
    /// The URDF link whose frame is the body frame.
    pub name: String,
    pub mass: MassProperties,
    pub colliders: Vec<ColliderSpec>,
}

/// A moving revolute joint between two bodies.
#[derive(Clone, Debug)]
pub(crate) struct JointSpec {
    /// Index in [`JOINT_NAMES`].
    pub index: usize,
    pub parent: usize,
    pub child: usize,
    /// The joint frame (at angle 0) in the parent body frame.
    pub origin: Pose,
    /// The rotation axis (unit) in the child body frame (= joint frame).
    pub axis: Vector,
    pub limits: [f64; 2],
    /// Maximum torque (N m), from the URDF `limit effort`.
    pub effort: f64,
    /// Maximum speed (rad/s), from the URDF `limit velocity`.
    pub velocity: f64,
    /// Viscous joint damping (N m s/rad), from the URDF `dynamics damping`.
    pub damping: f64,
}

/// The robot as rigid bodies and moving joints; body 0 is the torso (the free-floating root).
#[derive(Clone)]
pub(crate) struct RobotModel {
    pub bodies: Vec<BodySpec>,
    /// Moving joints, parents before children.
    pub joints: Vec<JointSpec>,
    /// Body of the left and right foot.
    pub feet: [usize; 2],
    /// The `l_sole` / `r_sole` frames in their foot body frame.
    pub soles: [Pose; 2],
    /// The IMU frame in the torso body frame.
    pub imu: Pose,
}

/// Numbers read from the URDF itself, to check a model against the data.
#[derive(Clone, Debug, PartialEq)]
pub struct UrdfSummary {
    /// Sum of all `<inertial>` masses (kg).
    pub total_mass: f64,
    /// Number of revolute joints.
    pub revolute_joints: usize,
    /// Names of the revolute joints, in file order.
    pub revolute_names: Vec<String>,
}

/// Reads the mass and joint count straight from the shipped URDF.
pub fn urdf_summary() -> Result<UrdfSummary, PhysicsError> {
    let robot = parse_urdf()?;
    let revolute_names: Vec<String> = robot
        .joints
        .iter()
        .filter(|j| matches!(j.joint_type, urdf_rs::JointType::Revolute))
        .map(|j| j.name.clone())
        .collect();
    Ok(UrdfSummary {
        total_mass: robot.links.iter().map(|l| l.inertial.mass.value).sum(),
        revolute_joints: revolute_names.len(),
        revolute_names,
    })
}

/// Forward kinematics of the simulated robot: the `l_sole` and `r_sole` frames (index 0 left,
/// 1 right) in the torso frame for the joint angles `q` ([`JOINT_NAMES`] order, rad), through
/// the bodies and joint frames the simulation builds from the URDF. Lets a caller check that
/// its own kinematics (the walking engine's IK) matches the robot that is simulated.
pub fn sole_poses_in_torso(q: &[f64; NUM_JOINTS]) -> Result<[Isometry3<f64>; 2], PhysicsError> {
    let full = ModelConfig {
        variant: ModelVariant::Full20,
        extra_mass_kg: 0.0,
    };
    let model = RobotModel::build(&full, q)?;
    let mut poses = vec![Pose::IDENTITY; model.bodies.len()];
    for j in &model.joints {
        let rot = Rotation::from_axis_angle(j.axis, q[j.index] as Real);
        poses[j.child] = poses[j.parent] * j.origin * Pose::from_rotation(rot);
    }
    Ok([0, 1].map(|k| iso(&(poses[model.feet[k]] * model.soles[k]))))
}

/// The URDF limits (lower, upper) of the 20 joints in [`JOINT_NAMES`] order (rad), as the
/// simulation's servos clamp targets to them.
pub fn joint_limits() -> Result<[(f64, f64); NUM_JOINTS], PhysicsError> {
    let full = ModelConfig {
        variant: ModelVariant::Full20,
        extra_mass_kg: 0.0,
    };
    let model = RobotModel::build(&full, &STAND_POSE)?;
    let mut limits = [(0.0, 0.0); NUM_JOINTS];
    for j in &model.joints {
        limits[j.index] = (j.limits[0], j.limits[1]);
    }
    Ok(limits)
}

fn parse_urdf() -> Result<urdf_rs::Robot, PhysicsError> {
    urdf_rs::read_from_string(WOLFGANG_URDF)
        .map_err(|e| PhysicsError::Urdf(format!("data/wolfgang.urdf: {e}")))
}

fn urdf_pose(p: &urdf_rs::Pose) -> Pose {
    Pose::from_parts(
        Vector::new(p.xyz[0] as Real, p.xyz[1] as Real, p.xyz[2] as Real),
        // URDF rpy: fixed-axis roll, pitch, yaw, i.e. R = Rz(yaw) Ry(pitch) Rx(roll).
        Rotation::from_rotation_z(p.rpy[2] as Real)
            * Rotation::from_rotation_y(p.rpy[1] as Real)
            * Rotation::from_rotation_x(p.rpy[0] as Real),
    )
}

/// Half extents of the bounding box of one collision primitive, in the frame it is posed in.
fn primitive_half_extents(geometry: &urdf_rs::Geometry, pose: &Pose) -> Option<Vector> {
    let r = abs_rotation_matrix(pose.rotation);
    match geometry {
        urdf_rs::Geometry::Box { size } => Some(
            r * Vector::new(
                size[0] as Real / 2.0,
                size[1] as Real / 2.0,
                size[2] as Real / 2.0,
            ),
        ),
        urdf_rs::Geometry::Cylinder { radius, length }
        | urdf_rs::Geometry::Capsule { radius, length } => {
            let axis = pose.rotation * Vector::Z;
            let (radius, half) = (*radius as Real, *length as Real / 2.0);
            let capsule = matches!(geometry, urdf_rs::Geometry::Capsule { .. });
            let ext = |a: Real| {
                let side = radius * (1.0 - a * a).max(0.0).sqrt();
                a.abs() * half + if capsule { radius } else { side }
            };
            Some(Vector::new(ext(axis.x), ext(axis.y), ext(axis.z)))
        }
        urdf_rs::Geometry::Sphere { radius } => Some(Vector::splat(*radius as Real)),
        urdf_rs::Geometry::Mesh { .. } => None,
    }
}

/// The matrix of absolute values of a rotation, as a linear map (for box extents).
fn abs_rotation_matrix(q: Rotation) -> rapier3d::math::Matrix {
    let m = rapier3d::math::Matrix::from_quat(q);
    rapier3d::math::Matrix::from_cols(m.x_axis.abs(), m.y_axis.abs(), m.z_axis.abs())
}

/// The colliders of one link in its own frame: the cleat sphere for cleat links, otherwise one
/// box bounding all its collision primitives.
fn link_colliders(link: &urdf_rs::Link) -> Vec<(SharedShape, Pose, ColliderKind)> {
    let sphere = link.collision.iter().find_map(|c| match c.geometry {
        urdf_rs::Geometry::Sphere { radius } => Some((radius as Real, urdf_pose(&c.origin))),
        _ => None,
    });
    if let Some((radius, pose)) = sphere {
        return vec![(SharedShape::ball(radius), pose, ColliderKind::Cleat)];
    }
    let mut lo = Vector::splat(Real::INFINITY);
    let mut hi = Vector::splat(Real::NEG_INFINITY);
    for c in &link.collision {
        let pose = urdf_pose(&c.origin);
        if let Some(h) = primitive_half_extents(&c.geometry, &pose) {
            lo = lo.min(pose.translation - h);
            hi = hi.max(pose.translation + h);
        }
    }
    if lo.x > hi.x {
        return Vec::new();
    }
    let half = (hi - lo) / 2.0;
    vec![(
        SharedShape::cuboid(half.x, half.y, half.z),
        Pose::from_translation((lo + hi) / 2.0),
        ColliderKind::Link,
    )]
}

impl RobotModel {
    /// Builds the model from the shipped URDF. `stand` gives the angles at which welded joints
    /// are frozen ([`ModelVariant::Legs12`]).
    pub fn build(config: &ModelConfig, stand: &[f64; NUM_JOINTS]) -> Result<Self, PhysicsError> {
        let robot = parse_urdf()?;
        let urdf_mass: f64 = robot.links.iter().map(|l| l.inertial.mass.value).sum();
        if !config.extra_mass_kg.is_finite() || config.extra_mass_kg < -0.5 * urdf_mass {
            return Err(PhysicsError::InvalidConfig(format!(
                "model.extra_mass_kg = {}: must be finite and >= {:.3} (half the URDF's \
                 {urdf_mass:.3} kg taken away)",
                config.extra_mass_kg,
                -0.5 * urdf_mass
            )));
        }
        let mass_scale = (urdf_mass + config.extra_mass_kg) / urdf_mass;

        let link_index: HashMap<&str, usize> = robot
            .links
            .iter()
            .enumerate()
            .map(|(i, l)| (l.name.as_str(), i))
            .collect();
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); robot.links.len()];
        let mut is_child = vec![false; robot.links.len()];
        for (j, joint) in robot.joints.iter().enumerate() {
            let (Some(&p), Some(&c)) = (
                link_index.get(joint.parent.link.as_str()),
                link_index.get(joint.child.link.as_str()),
            ) else {
                return Err(PhysicsError::Urdf(format!(
                    "data/wolfgang.urdf: joint {} names an unknown link",
                    joint.name
                )));
            };
            children[p].push(j);
            is_child[c] = true;
        }
        let roots: Vec<usize> = (0..robot.links.len()).filter(|&l| !is_child[l]).collect();
        let &[root] = roots.as_slice() else {
            return Err(PhysicsError::Urdf(format!(
                "data/wolfgang.urdf: expected one root link, found {}",
                roots.len()
            )));
        };

        // Walk the tree from the root, assigning every link to a body and a pose in that body.
        let mut bodies: Vec<BodySpec> = vec![BodySpec {
            name: "torso".to_string(),
            mass: MassProperties::default(),
            colliders: Vec::new(),
        }];
        let mut joints = Vec::new();
        let mut link_body = vec![(usize::MAX, Pose::IDENTITY); robot.links.len()];
        link_body[root] = (0, Pose::IDENTITY);
        let mut stack = vec![root];
        let mut order = Vec::new();
        while let Some(l) = stack.pop() {
            order.push(l);
            for &j in children[l].iter().rev() {
                let joint = &robot.joints[j];
                let c = link_index[joint.child.link.as_str()];
                let (body, in_body) = link_body[l];
                let origin = in_body * urdf_pose(&joint.origin);
                let axis = Vector::new(
                    joint.axis.xyz[0] as Real,
                    joint.axis.xyz[1] as Real,
                    joint.axis.xyz[2] as Real,
                )
                .normalize_or_zero();
                let revolute = matches!(joint.joint_type, urdf_rs::JointType::Revolute);
                let index = JOINT_NAMES.iter().position(|n| *n == joint.name);
                match (revolute, index) {
                    (true, Some(index))
                        if config.variant == ModelVariant::Full20 || index < NUM_LEG_JOINTS =>
                    {
                        bodies.push(BodySpec {
                            name: joint.child.link.clone(),
                            mass: MassProperties::default(),
                            colliders: Vec::new(),
                        });
                        let child = bodies.len() - 1;
                        let dynamics = joint.dynamics.as_ref();
                        joints.push(JointSpec {
                            index,
                            parent: body,
                            child,
                            origin,
                            axis,
                            limits: [joint.limit.lower, joint.limit.upper],
                            effort: joint.limit.effort,
                            velocity: joint.limit.velocity,
                            damping: dynamics.map_or(0.0, |d| d.damping),
                        });
                        link_body[c] = (child, Pose::IDENTITY);
                    }
                    (true, Some(index)) => {
                        let weld = Rotation::from_axis_angle(axis, stand[index] as Real);
                        link_body[c] = (body, origin * Pose::from_rotation(weld));
                    }
                    (true, None) => {
                        return Err(PhysicsError::Urdf(format!(
                            "data/wolfgang.urdf: revolute joint {} is not one of the 20 known joints",
                            joint.name
                        )));
                    }
                    (false, _) => link_body[c] = (body, origin),
                }
                stack.push(c);
            }
        }

        for &l in &order {
            let link = &robot.links[l];
            let (body, in_body) = link_body[l];
            let i = &link.inertial.inertia;
            let s = mass_scale as Real;
            #[rustfmt::skip]
            let inertia = rapier3d::math::Matrix::from_cols_array(&[
                i.ixx as Real, i.ixy as Real, i.ixz as Real,
                i.ixy as Real, i.iyy as Real, i.iyz as Real,
                i.ixz as Real, i.iyz as Real, i.izz as Real,
            ]) * s;
            let mass = link.inertial.mass.value as Real * s;
            let local = MassProperties::with_inertia_matrix(Vector::ZERO, mass, inertia)
                .transform_by(&urdf_pose(&link.inertial.origin));
            bodies[body].mass += local.transform_by(&in_body);
            for (shape, pose, kind) in link_colliders(link) {
                bodies[body].colliders.push(ColliderSpec {
                    link: link.name.clone(),
                    shape,
                    pose: in_body * pose,
                    kind,
                });
            }
        }

        let frame = |name: &str| -> Result<(usize, Pose), PhysicsError> {
            link_index
                .get(name)
                .map(|&l| link_body[l])
                .ok_or_else(|| PhysicsError::Urdf(format!("data/wolfgang.urdf: no link {name}")))
        };
        let (left_foot, left_sole) = frame("l_sole")?;
        let (right_foot, right_sole) = frame("r_sole")?;
        let (imu_body, imu) = frame("imu_frame_uncalibrated")?;
        if imu_body != 0 || joints.len() != expected_joints(config.variant) {
            return Err(PhysicsError::Urdf(
                "data/wolfgang.urdf: unexpected kinematic structure".to_string(),
            ));
        }
        Ok(Self {
            bodies,
            joints,
            feet: [left_foot, right_foot],
            soles: [left_sole, right_sole],
            imu,
        })
    }
}

fn expected_joints(variant: ModelVariant) -> usize {
    match variant {
        ModelVariant::Legs12 => NUM_LEG_JOINTS,
        ModelVariant::Full20 => NUM_JOINTS,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn feet_stand_on_four_cleats_below_the_sole_box() {
        let model = RobotModel::build(&ModelConfig::default(), &STAND_POSE).unwrap();
        for &foot in &model.feet {
            let body = &model.bodies[foot];
            let cleat_bottoms: Vec<Real> = body
                .colliders
                .iter()
                .filter(|c| c.kind == ColliderKind::Cleat)
                .map(|c| c.pose.translation.z - c.shape.as_ball().unwrap().radius)
                .collect();
            assert_eq!(cleat_bottoms.len(), 4, "{}", body.name);
            let lowest = cleat_bottoms
                .iter()
                .copied()
                .fold(Real::INFINITY, Real::min);
            let highest = cleat_bottoms
                .iter()
                .copied()
                .fold(Real::NEG_INFINITY, Real::max);
            let spread = highest - lowest;
            assert!(
                spread < 1e-4,
                "cleats of {} not coplanar: {cleat_bottoms:?}",
                body.name
            );
            let boxes: Vec<&ColliderSpec> = body
                .colliders
                .iter()
                .filter(|c| c.kind == ColliderKind::Link)
                .collect();
            assert_eq!(boxes.len(), 1, "{}: one sole box", body.name);
            let half = boxes[0].shape.as_cuboid().unwrap().half_extents;
            let box_bottom = boxes[0].pose.translation.z - half.z;
            // Wolfgang's sole plate is 0.154 m x 0.106 m; the box also bounds the toe/heel strips.
            assert!(half.x * 2.0 > 0.1 && half.y * 2.0 > 0.15, "{half:?}");
            let gap = box_bottom - highest;
            assert!(
                gap > 0.005,
                "{}: sole box only {gap} m above the cleat tips",
                body.name
            );
        }
    }

    #[test]
    fn welded_model_keeps_every_link_mass_on_fewer_bodies() {
        let legs = RobotModel::build(&ModelConfig::default(), &STAND_POSE).unwrap();
        let full = RobotModel::build(
            &ModelConfig {
                variant: ModelVariant::Full20,
                extra_mass_kg: 0.0,
            },
            &STAND_POSE,
        )
        .unwrap();
        let mass = |m: &RobotModel| m.bodies.iter().map(|b| b.mass.mass()).sum::<Real>();
        assert!((mass(&legs) - mass(&full)).abs() < 1e-4);
        assert_eq!((legs.bodies.len(), full.bodies.len()), (13, 21));
        // Torso + arms + head in the 12-joint model: 2.0839 + 2·0.4777 + 0.1482 + 0.3014 kg.
        assert!((legs.bodies[0].mass.mass() - 3.489).abs() < 2e-3);
        let lighter = ModelConfig {
            variant: ModelVariant::Legs12,
            extra_mass_kg: -0.61,
        };
        let lighter = RobotModel::build(&lighter, &STAND_POSE).unwrap();
        assert!((mass(&lighter) - (mass(&legs) - 0.61)).abs() < 1e-3);
        let bad = ModelConfig {
            variant: ModelVariant::Legs12,
            extra_mass_kg: -3.1,
        };
        let err = RobotModel::build(&bad, &STAND_POSE)
            .err()
            .unwrap()
            .to_string();
        assert!(err.contains("extra_mass_kg"), "{err}");
    }
}
