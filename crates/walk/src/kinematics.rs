//! Forward and inverse kinematics of the Wolfgang-OP's two 6-DoF legs.
//!
//! The chain torso → hip yaw → hip roll → hip pitch → knee → ankle pitch → ankle roll → sole
//! is taken joint by joint from the URDF the physics crate simulates
//! (`crates/physics/data/wolfgang.urdf`, bitbots_main 2026): each joint is
//! `Trans(xyz) · Rot(rpy) · Rot(axis, q)`, exactly as URDF defines it, and the sole frame
//! (`l_sole` / `r_sole`) is the IK tip, as in the Bit-Bots walking engine. One robot geometry
//! serves both: this crate stays pure math (no URDF parser), so the numbers are copied here and
//! `env`'s tests (which see both crates) check that this forward kinematics and the joint limits
//! equal those of the physics model built from the file. Against the thesis-era file
//! (`reference/wolfgang/robot.urdf`, 2022) only the right ankle-roll origin (1.54833 → π/2)
//! and some joint limits differ; the leg lengths are the same.
//!
//! Inverse kinematics is closed-form on an idealised copy of the chain measured from the URDF at
//! zero angles (vertical yaw axis, hip roll and pitch meeting 0.0231 m in front of the yaw axis,
//! three parallel pitch axes, ankle pitch and roll meeting in one point), followed by a few
//! Newton steps on the exact chain. The hip-pitch direction p must be perpendicular to the
//! foot's roll axis u and must hold the ankle at the leg's lateral offset d from the hip
//! (p·(A − Y) = d for any point Y of the yaw axis, because the 0.0231 m offset is perpendicular
//! to p), which fixes yaw and roll; the knee and hip pitch follow from the triangle of thigh and
//! shank, the ankle from the remaining rotation. A target out of reach is clamped to the
//! nearest reachable pose of that construction, joints to the URDF limits, and the solution
//! says so; no output is ever NaN.

#[cfg(test)]
mod tests;
mod urdf;

use crate::footstep::Foot;
use crate::pose::wrap_angle;
use nalgebra::{
    Isometry3, Matrix6, Point3, Rotation3, Translation3, Unit, UnitQuaternion, Vector3, Vector6,
};
use thiserror::Error;
use urdf::{LEFT_LEG, RIGHT_LEG};

/// Leg joint names in the order of a joint vector: left leg first, each leg from hip to ankle.
pub const LEG_JOINT_NAMES: [&str; 12] = [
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
];

/// Arm and head joints with the angles they hold while walking [rad]: the `walkready_sim`
/// animation of the Wolfgang-OP (`reference/wolfgang/animations/walkready_sim.json`, given there
/// in degrees). The walking engine does not move them.
pub const UPPER_BODY_WALKING_POSE: [(&str, f64); 8] = [
    ("HeadPan", 0.0),
    ("HeadTilt", 0.0),
    ("LShoulderPitch", 75.279_102_668_062_22 * DEG),
    ("LShoulderRoll", -0.020_062_925_889_149_368 * DEG),
    ("LElbow", 35.864_714_335_529_32 * DEG),
    ("RShoulderPitch", -75.589_265_475_301_99 * DEG),
    ("RShoulderRoll", 0.019_571_467_194_590_405 * DEG),
    ("RElbow", -36.103_752_374_469_14 * DEG),
];

const DEG: f64 = std::f64::consts::PI / 180.0;

/// Most Newton iterations after the closed-form solution (which lands within ~1e-5 of a
/// walking target; two iterations then reach [`NEWTON_TOLERANCE`]).
const NEWTON_ITERATIONS: usize = 6;
/// Newton stops once position [m] plus orientation [rad] error is below this.
const NEWTON_TOLERANCE: f64 = 1e-13;
/// Errors up to this count as reaching the target.
pub const REACH_TOLERANCE: f64 = 1e-6;
/// Why the inverse kinematics refused a target.
#[derive(Debug, Error, PartialEq)]
pub enum IkError {
    /// The target pose holds NaN or an infinity.
    #[error("IK target for the {0:?} leg is not finite")]
    NonFinite(Foot),
}

/// The joint angles found for a target and how well they reach it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IkSolution {
    /// Hip yaw, hip roll, hip pitch, knee, ankle pitch, ankle roll [rad], within the URDF limits.
    pub joints: [f64; 6],
    /// Distance between the reached and the wanted sole position [m].
    pub position_error: f64,
    /// Angle between the reached and the wanted sole orientation [rad].
    pub orientation_error: f64,
    /// Whether the target was out of reach (beyond the leg's length or the joint limits), so
    /// that the joints reach the nearest pose instead.
    pub clamped: bool,
}

impl IkSolution {
    /// Whether the target was reached within [`REACH_TOLERANCE`].
    pub fn reached(&self) -> bool {
        !self.clamped
            && self.position_error <= REACH_TOLERANCE
            && self.orientation_error <= REACH_TOLERANCE
    }
}

/// The idealised chain used by the closed-form solution, measured at zero joint angles.
#[derive(Clone, Debug)]
struct Ideal {
    /// Signs mapping canonical rotations (yaw about +z, roll about +x, pitches about +y,
    /// ankle roll about the foot's forward axis) to joint angles.
    sign: [f64; 6],
    /// A point on the hip yaw axis.
    yaw_point: Vector3<f64>,
    /// Hip roll/pitch centre relative to `yaw_point` at zero yaw.
    hip_offset: Vector3<f64>,
    /// Lateral offset of the ankle from the hip along the pitch axis [m].
    lateral: f64,
    /// Thigh (hip → knee) and shank (knee → ankle) in the sagittal (x, z) plane.
    thigh: [f64; 2],
    shank: [f64; 2],
    /// The ankle point (pitch ∩ roll axes) in the sole frame.
    ankle_in_sole: Vector3<f64>,
    /// The ankle roll axis (pointing forward) in the sole frame.
    roll_axis_in_sole: Vector3<f64>,
    /// Tilt of the ankle roll axis in the sagittal plane: that axis is Ry(β)·x.
    roll_axis_tilt: f64,
    /// Sole orientation at zero angles.
    sole_rotation: Rotation3<f64>,
}

/// One leg's kinematics: forward kinematics of the URDF chain and its inverse.
#[derive(Clone, Debug)]
pub struct LegKinematics {
    foot: Foot,
    origins: [Isometry3<f64>; 6],
    axes: [Unit<Vector3<f64>>; 6],
    limits: [(f64, f64); 6],
    sole: Isometry3<f64>,
    ideal: Ideal,
}

fn iso(xyz: [f64; 3], rpy: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    )
}

fn signum(x: f64) -> f64 {
    if x < 0.0 { -1.0 } else { 1.0 }
}

/// The closest point to the line (`p`, `d`) on the line (`q`, `e`) and vice versa, averaged:
/// the "intersection" of two nearly intersecting axes.
fn axes_meet(p: Vector3<f64>, d: Vector3<f64>, q: Vector3<f64>, e: Vector3<f64>) -> Vector3<f64> {
    let w = p - q;
    let (a, b, c) = (d.dot(&d), d.dot(&e), e.dot(&e));
    let (dd, ee) = (d.dot(&w), e.dot(&w));
    let den = a * c - b * b;
    let s = (b * ee - c * dd) / den;
    let t = (a * ee - b * dd) / den;
    0.5 * ((p + d * s) + (q + e * t))
}

/// Canonical pitch rotation about +y acting on (x, z): adds θ to atan2(x, z).
fn rot_xz(v: [f64; 2], theta: f64) -> [f64; 2] {
    let (s, c) = theta.sin_cos();
    [v[0] * c + v[1] * s, -v[0] * s + v[1] * c]
}

impl LegKinematics {
    /// The left or the right leg of the Wolfgang-OP.
    pub fn new(foot: Foot) -> Self {
        let spec = match foot {
            Foot::Left => &LEFT_LEG,
            Foot::Right => &RIGHT_LEG,
        };
        let origins = spec.joints.each_ref().map(|j| iso(j.xyz, j.rpy));
        let axes = spec
            .joints
            .each_ref()
            .map(|j| Unit::new_normalize(Vector3::new(j.axis[0], j.axis[1], j.axis[2])));
        let limits = spec.joints.each_ref().map(|j| (j.lower, j.upper));
        let sole = iso(spec.sole_xyz, spec.sole_rpy);
        let mut leg = LegKinematics {
            foot,
            origins,
            axes,
            limits,
            sole,
            ideal: Ideal {
                sign: [1.0; 6],
                yaw_point: Vector3::zeros(),
                hip_offset: Vector3::zeros(),
                lateral: 0.0,
                thigh: [0.0; 2],
                shank: [0.0; 2],
                ankle_in_sole: Vector3::zeros(),
                roll_axis_in_sole: Vector3::x(),
                roll_axis_tilt: 0.0,
                sole_rotation: Rotation3::identity(),
            },
        };
        leg.ideal = leg.measure();
        leg
    }

    /// Measures the idealised chain from the URDF chain at zero joint angles.
    fn measure(&self) -> Ideal {
        let (frames, tip) = self.frames(&[0.0; 6]);
        let axis = |i: usize| frames[i].rotation * self.axes[i].into_inner();
        let point = |i: usize| frames[i].translation.vector;
        let canonical = [
            Vector3::z(),
            Vector3::x(),
            Vector3::y(),
            Vector3::y(),
            Vector3::y(),
            Vector3::x(),
        ];
        let sign: [f64; 6] = std::array::from_fn(|i| signum(axis(i).dot(&canonical[i])));
        let hip = axes_meet(point(1), axis(1), point(2), axis(2));
        let knee = point(3);
        let ankle = axes_meet(point(4), axis(4), point(5), axis(5));
        // The yaw axis is vertical: take its point at the hip's height.
        let yaw_point = Vector3::new(point(0).x, point(0).y, hip.z);
        let pitch_dir = axis(2) * sign[2];
        // Knee point measured in the sagittal plane through the hip.
        let knee_plane = knee - pitch_dir * (knee - hip).dot(&pitch_dir);
        let roll_dir = axis(5) * sign[5];
        let sole_inv = tip.inverse();
        Ideal {
            sign,
            yaw_point,
            hip_offset: hip - yaw_point,
            lateral: (ankle - hip).dot(&pitch_dir),
            thigh: [knee_plane.x - hip.x, knee_plane.z - hip.z],
            shank: [ankle.x - knee_plane.x, ankle.z - knee_plane.z],
            ankle_in_sole: sole_inv.transform_point(&Point3::from(ankle)).coords,
            roll_axis_in_sole: sole_inv.rotation * roll_dir,
            roll_axis_tilt: (-roll_dir.z).atan2(roll_dir.x),
            sole_rotation: tip.rotation.to_rotation_matrix(),
        }
    }

    /// Which leg this is.
    pub fn foot(&self) -> Foot {
        self.foot
    }

    /// The URDF limits (lower, upper) of the six joints [rad].
    pub fn limits(&self) -> &[(f64, f64); 6] {
        &self.limits
    }

    /// Each joint's frame (after its rotation) and the sole, in the torso frame.
    fn frames(&self, q: &[f64; 6]) -> ([Isometry3<f64>; 6], Isometry3<f64>) {
        let mut frames = [Isometry3::identity(); 6];
        let mut t = Isometry3::identity();
        for i in 0..6 {
            t *= self.origins[i];
            frames[i] = t;
            t *= UnitQuaternion::from_axis_angle(&self.axes[i], q[i]);
        }
        (frames, t * self.sole)
    }

    /// The sole pose in the torso frame for the given joint angles (forward kinematics).
    pub fn forward(&self, q: &[f64; 6]) -> Isometry3<f64> {
        self.frames(q).1
    }

    /// Joint angles that put the sole at `target` (in the torso frame).
    pub fn inverse(&self, target: &Isometry3<f64>) -> Result<IkSolution, IkError> {
        let finite = target.translation.vector.iter().all(|v| v.is_finite())
            && target.rotation.coords.iter().all(|v| v.is_finite());
        if !finite {
            return Err(IkError::NonFinite(self.foot));
        }
        // Refine only what the closed form could reach; the joint limits are applied last.
        let (mut q, mut clamped) = self.closed_form(target);
        let mut reached = None;
        if !clamped {
            reached = self.refine(target, &mut q);
        }
        if self.clamp_to_limits(&mut q) {
            clamped = true;
            reached = None;
        }
        let reached = reached.unwrap_or_else(|| self.forward(&q));
        Ok(IkSolution {
            joints: q,
            position_error: (reached.translation.vector - target.translation.vector).norm(),
            orientation_error: reached.rotation.angle_to(&target.rotation),
            clamped,
        })
    }

    /// Clamps the joints to their limits; true if any was outside.
    fn clamp_to_limits(&self, q: &mut [f64; 6]) -> bool {
        let mut clamped = false;
        for (v, &(lo, hi)) in q.iter_mut().zip(&self.limits) {
            let c = v.clamp(lo, hi);
            clamped |= c != *v;
            *v = c;
        }
        clamped
    }

    /// The closed-form solution on the idealised chain; true if the target had to be clamped.
    ///
    /// Two hip-pitch directions satisfy the constraints (the hip roll can be traded against the
    /// ankle roll); the one whose joints violate the limits least wins, and of two within the
    /// limits the one nearer the neutral pitch axis (+y).
    fn closed_form(&self, target: &Isometry3<f64>) -> ([f64; 6], bool) {
        let id = &self.ideal;
        let rot = target.rotation.to_rotation_matrix();
        let ankle = target.translation.vector + rot * id.ankle_in_sole;
        let u = rot * id.roll_axis_in_sole;
        // The pitch axis p: p·u = 0 and p·(ankle − yaw point) = lateral offset.
        let w = ankle - id.yaw_point;
        let w_perp = w - u * w.dot(&u);
        let wn = w_perp.norm();
        if wn <= 1e-9 {
            return (
                self.solve_with_pitch_axis(&rot, &ankle, &Vector3::y()).0,
                true,
            );
        }
        let e1 = w_perp / wn;
        let e2 = u.cross(&e1);
        let c = id.lateral / wn;
        let out_of_reach = c.abs() > 1.0;
        let c = c.clamp(-1.0, 1.0);
        let s = (1.0 - c * c).sqrt();
        let score = |q: &[f64; 6], p: &Vector3<f64>| {
            let miss: f64 = q
                .iter()
                .zip(&self.limits)
                .map(|(v, (lo, hi))| (lo - v).max(0.0) + (v - hi).max(0.0))
                .sum();
            (miss, -p.y)
        };
        // The neutral candidate first: if it is within the limits the other need not be tried.
        let (pa, pb) = (e1 * c + e2 * s, e1 * c - e2 * s);
        let (pa, pb) = if pa.y >= pb.y { (pa, pb) } else { (pb, pa) };
        let (qa, ca) = self.solve_with_pitch_axis(&rot, &ankle, &pa);
        let score_a = score(&qa, &pa);
        if score_a.0 == 0.0 {
            return (qa, ca || out_of_reach);
        }
        let (qb, cb) = self.solve_with_pitch_axis(&rot, &ankle, &pb);
        if score_a
            .partial_cmp(&score(&qb, &pb))
            .is_none_or(|o| o.is_le())
        {
            (qa, ca || out_of_reach)
        } else {
            (qb, cb || out_of_reach)
        }
    }

    /// The closed-form joints once the hip-pitch direction `p` is chosen; true if the leg could
    /// not reach the ankle point.
    fn solve_with_pitch_axis(
        &self,
        rot: &Rotation3<f64>,
        ankle: &Vector3<f64>,
        p: &Vector3<f64>,
    ) -> ([f64; 6], bool) {
        let id = &self.ideal;
        let roll = p.z.clamp(-1.0, 1.0).asin();
        let yaw = (-p.x).atan2(p.y);
        let r_yaw = Rotation3::from_axis_angle(&Vector3::z_axis(), yaw);
        let r_roll = Rotation3::from_axis_angle(&Vector3::x_axis(), roll);
        let r_hip = r_yaw * r_roll;
        // The ankle in the leg plane, relative to the hip centre.
        let hip = id.yaw_point + r_yaw * id.hip_offset;
        let d = r_hip.inverse() * (ankle - hip);
        let (dx, dz) = (d.x, d.z);
        let lt = id.thigh[0].hypot(id.thigh[1]);
        let ls = id.shank[0].hypot(id.shank[1]);
        let dist2 = dx * dx + dz * dz;
        let cos_knee = (dist2 - lt * lt - ls * ls) / (2.0 * lt * ls);
        let clamped = !(-1.0..=1.0).contains(&cos_knee);
        let delta = cos_knee.clamp(-1.0, 1.0).acos();
        let alpha_t = id.thigh[0].atan2(id.thigh[1]);
        let alpha_s = id.shank[0].atan2(id.shank[1]);
        // Two knee bends ±δ; take the one the knee's limits allow (or the closer one), and of two
        // allowed ones the forward bend (the knee's zero is hyperextended by ~0.29 rad).
        let knee_for = |dl: f64| wrap_angle(dl + alpha_t - alpha_s);
        let (lo, hi) = self.limits[3];
        let miss = |theta: f64| {
            let q = id.sign[3] * theta;
            (lo - q).max(0.0) + (q - hi).max(0.0)
        };
        let knee = [knee_for(delta), knee_for(-delta)]
            .into_iter()
            .min_by(|a, b| {
                (miss(*a), -a.abs())
                    .partial_cmp(&(miss(*b), -b.abs()))
                    .unwrap_or(std::cmp::Ordering::Equal)
            })
            .unwrap_or(0.0);
        let leg = {
            let s = rot_xz(id.shank, knee);
            [id.thigh[0] + s[0], id.thigh[1] + s[1]]
        };
        let hip_pitch = wrap_angle(dx.atan2(dz) - leg[0].atan2(leg[1]));
        // Remaining rotation: Ry(Θ + β)·Rx(γ) with Θ the summed pitch.
        let beta = id.roll_axis_tilt;
        let rest = r_hip.inverse()
            * rot
            * id.sole_rotation.inverse()
            * Rotation3::from_axis_angle(&Vector3::y_axis(), beta);
        let m = rest.matrix();
        let gamma = (-m[(1, 2)]).atan2(m[(1, 1)]);
        let alpha = (-m[(2, 0)]).atan2(m[(0, 0)]);
        let ankle_pitch = wrap_angle(alpha - beta - hip_pitch - knee);
        let canonical = [yaw, roll, hip_pitch, knee, ankle_pitch, gamma];
        let q = std::array::from_fn(|i| wrap_angle(id.sign[i] * canonical[i]));
        (q, clamped)
    }

    /// Newton steps on the exact chain; returns the sole pose of the final `q` if it converged.
    fn refine(&self, target: &Isometry3<f64>, q: &mut [f64; 6]) -> Option<Isometry3<f64>> {
        for _ in 0..NEWTON_ITERATIONS {
            let (frames, tip) = self.frames(q);
            let e_pos = target.translation.vector - tip.translation.vector;
            let e_rot = (target.rotation * tip.rotation.inverse()).scaled_axis();
            if e_pos.norm() + e_rot.norm() < NEWTON_TOLERANCE {
                return Some(tip);
            }
            let mut jac = Matrix6::zeros();
            for (i, (frame, axis)) in frames.iter().zip(&self.axes).enumerate() {
                let w = frame.rotation * axis.into_inner();
                let v = w.cross(&(tip.translation.vector - frame.translation.vector));
                jac.fixed_view_mut::<3, 1>(0, i).copy_from(&v);
                jac.fixed_view_mut::<3, 1>(3, i).copy_from(&w);
            }
            let err = Vector6::new(e_pos.x, e_pos.y, e_pos.z, e_rot.x, e_rot.y, e_rot.z);
            let dq = jac
                .lu()
                .solve(&err)
                .filter(|d| d.iter().all(|v| v.is_finite()))?;
            for (v, d) in q.iter_mut().zip(dq.iter()) {
                *v += d;
            }
        }
        None
    }
}
