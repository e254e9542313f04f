//! [`WorldSnapshot`]: the complete simulation state of a [`World`], to restore it later (or in
//! another process) and step on bit for bit as if it had never stopped.
//!
//! The rapier state — bodies, colliders, multibody and impulse joints, island manager, broad
//! phase, narrow phase with its contact cache (the warm-start impulses), integration
//! parameters, gravity — goes through rapier's own `serde-serialize` support, together with the
//! handles this crate keeps into it. It is stored as CBOR bytes, written as base64 when the
//! snapshot itself is serialised: CBOR keeps every f32 exactly, infinities included (rapier's
//! state holds about 200 of them, which JSON writes as `null` and cannot read back), and takes
//! 127 kB where JSON text would take 221 kB (a standing robot; base64 adds a third). The
//! robot model is not part of a snapshot: it follows from the
//! [`WorldConfig`], so restoring into a world of the same configuration reuses its model. The
//! rapier pipelines and the CCD solver are scratch space that rapier rebuilds every step.

use std::fmt;

use rapier3d::prelude::{ColliderHandle, PhysicsWorld, RigidBodyHandle};
use serde::{Deserialize, Serialize};

use super::contacts::StartOverlaps;
use super::{BlowUp, JointHandles, World, WorldConfig};
use crate::PhysicsError;
use crate::servo::ServoState;

/// Everything a [`World`] needs besides its config and model to continue exactly where a
/// [`World::snapshot`] was taken, as [`World::restore`] takes it. Opaque: the rapier state is
/// stored as bytes; only the configuration, time and blow-up status can be read.
///
/// Serialisable (serde) into any format, e.g. JSON inside a training checkpoint:
///
/// ```
/// use physics::{StepOutcome, World, WorldConfig, WorldSnapshot};
///
/// let mut world = World::new(WorldConfig::default())?;
/// assert_eq!(world.step_for(0.1), StepOutcome::Ok);
/// let json = serde_json::to_string(&world.snapshot()?).unwrap();
///
/// let snapshot: WorldSnapshot = serde_json::from_str(&json).unwrap();
/// let mut copy = World::from_snapshot(&snapshot)?;
/// world.step();
/// copy.step();
/// assert_eq!(copy.sensors(), world.sensors());
/// # Ok::<(), physics::PhysicsError>(())
/// ```
#[derive(Clone, PartialEq, Serialize, Deserialize)]
pub struct WorldSnapshot {
    config: WorldConfig,
    time: f64,
    blown_up: Option<BlowUp>,
    servos: ServoState,
    /// [`RapierState`] as CBOR.
    #[serde(with = "base64_bytes")]
    rapier: Vec<u8>,
}

impl fmt::Debug for WorldSnapshot {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("WorldSnapshot")
            .field("config", &self.config)
            .field("time", &self.time)
            .field("blown_up", &self.blown_up)
            .field("rapier_bytes", &self.rapier.len())
            .finish_non_exhaustive()
    }
}

impl WorldSnapshot {
    /// The configuration of the world it was taken from (a world restoring it must have the
    /// same).
    pub fn config(&self) -> &WorldConfig {
        &self.config
    }

    /// Simulated time since the world's last reset when the snapshot was taken (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Whether the world had blown up when the snapshot was taken.
    pub fn blown_up(&self) -> Option<&BlowUp> {
        self.blown_up.as_ref()
    }

    /// Size of the stored rapier state (bytes; base64 text is 4/3 of it).
    pub fn rapier_bytes(&self) -> usize {
        self.rapier.len()
    }
}

/// The rapier world and this crate's handles into it, written from a borrowed world.
#[derive(Serialize)]
struct RapierStateRef<'a> {
    physics: &'a PhysicsWorld,
    bodies: &'a [RigidBodyHandle],
    joints: &'a JointHandles,
    foot_colliders: &'a [Vec<ColliderHandle>; 2],
    ground: ColliderHandle,
    ball: Option<RigidBodyHandle>,
    start_overlaps: &'a StartOverlaps,
}

/// [`RapierStateRef`] read back.
#[derive(Deserialize)]
struct RapierState {
    physics: PhysicsWorld,
    bodies: Vec<RigidBodyHandle>,
    joints: JointHandles,
    foot_colliders: [Vec<ColliderHandle>; 2],
    ground: ColliderHandle,
    ball: Option<RigidBodyHandle>,
    /// Absent from snapshots written before obstacles let parts that start inside them pass.
    #[serde(default)]
    start_overlaps: StartOverlaps,
}

fn snapshot_error(message: impl fmt::Display) -> PhysicsError {
    PhysicsError::Snapshot(message.to_string())
}

/// The fields in which two configurations differ, as `field: saved vs this` lines.
fn config_differences(saved: &WorldConfig, this: &WorldConfig) -> Vec<String> {
    let mut out = Vec::new();
    macro_rules! compare {
        ($($field:ident),*) => {$(
            if saved.$field != this.$field {
                out.push(format!(
                    "{}: saved {:?}, this world {:?}",
                    stringify!($field),
                    saved.$field,
                    this.$field
                ));
            }
        )*};
    }
    compare!(
        model,
        joint_solver,
        dt,
        solver_iterations,
        pgs_iterations,
        servo,
        ground_friction,
        stand_pose,
        ball,
        fixed_base
    );
    out
}

impl World {
    /// The complete simulation state, for [`World::restore`]. Fails only if rapier's state
    /// cannot be encoded (which would be a bug).
    pub fn snapshot(&self) -> Result<WorldSnapshot, PhysicsError> {
        let state = RapierStateRef {
            physics: &self.physics,
            bodies: &self.bodies,
            joints: &self.joints,
            foot_colliders: &self.foot_colliders,
            ground: self.ground,
            ball: self.ball,
            start_overlaps: &self.start_overlaps,
        };
        let mut rapier = Vec::new();
        ciborium::into_writer(&state, &mut rapier)
            .map_err(|e| snapshot_error(format!("encoding the rapier state failed: {e}")))?;
        Ok(WorldSnapshot {
            config: self.config.clone(),
            time: self.time,
            blown_up: self.blown_up.clone(),
            servos: self.servos.state(),
            rapier,
        })
    }

    /// Puts this world in the state of `snapshot`, taken from a world with the same
    /// configuration (the robot model is reused). Stepping on then gives exactly what the
    /// snapshot's world gives. Fails, leaving this world unchanged, if the configurations
    /// differ (the error names each differing field) or the snapshot is damaged.
    pub fn restore(&mut self, snapshot: &WorldSnapshot) -> Result<(), PhysicsError> {
        let differences = config_differences(&snapshot.config, &self.config);
        if !differences.is_empty() {
            return Err(snapshot_error(format!(
                "the snapshot is of a world with another configuration: {}",
                differences.join("; ")
            )));
        }
        let state: RapierState = ciborium::from_reader(snapshot.rapier.as_slice())
            .map_err(|e| snapshot_error(format!("the rapier state is damaged: {e}")))?;
        self.check_fits(&state)?;
        self.physics = state.physics;
        self.bodies = state.bodies;
        self.joints = state.joints;
        self.foot_colliders = state.foot_colliders;
        self.ground = state.ground;
        self.ball = state.ball;
        self.start_overlaps = state.start_overlaps;
        self.servos.set_state(&snapshot.servos);
        self.time = snapshot.time;
        self.blown_up = snapshot.blown_up.clone();
        Ok(())
    }

    /// A new world (model built from the snapshot's configuration) in the snapshot's state.
    pub fn from_snapshot(snapshot: &WorldSnapshot) -> Result<Self, PhysicsError> {
        let mut world = World::new(snapshot.config.clone())?;
        world.restore(snapshot)?;
        Ok(world)
    }

    /// Checks that every handle of a decoded state points into its rapier sets and that the
    /// robot has this model's bodies and joints, so that no later lookup can panic.
    fn check_fits(&self, state: &RapierState) -> Result<(), PhysicsError> {
        let p = &state.physics;
        let body_ok = |h: &RigidBodyHandle| p.bodies.get(*h).is_some();
        let collider_ok = |h: &ColliderHandle| p.colliders.get(*h).is_some();
        if state.bodies.len() != self.model.bodies.len() || !state.bodies.iter().all(body_ok) {
            return Err(snapshot_error(format!(
                "the robot has {} bodies, this model {}, or a body handle is dangling",
                state.bodies.len(),
                self.model.bodies.len()
            )));
        }
        let joints_ok = match &state.joints {
            JointHandles::Multibody(handles) => {
                handles.len() == self.model.joints.len()
                    && handles.iter().all(|&h| p.multibody_joints.get(h).is_some())
            }
            JointHandles::Impulse(handles) => {
                handles.len() == self.model.joints.len()
                    && handles.iter().all(|&h| p.impulse_joints.get(h).is_some())
            }
        };
        let solver_ok = matches!(
            (&state.joints, self.config.joint_solver),
            (JointHandles::Multibody(_), super::JointSolver::Multibody)
                | (JointHandles::Impulse(_), super::JointSolver::Impulse)
        );
        if !(joints_ok && solver_ok) {
            return Err(snapshot_error(
                "the robot's joints do not match this model and joint solver",
            ));
        }
        let colliders_ok = state.foot_colliders.iter().flatten().all(collider_ok)
            && collider_ok(&state.ground)
            && state.ball.as_ref().is_none_or(body_ok);
        if !colliders_ok {
            return Err(snapshot_error(
                "a foot, ground or ball handle points to nothing",
            ));
        }
        Ok(())
    }
}

/// Bytes as one base64 string (compact in JSON, which would write a number per byte).
mod base64_bytes {
    use base64::Engine;
    use base64::engine::general_purpose::STANDARD;
    use serde::{Deserialize, Deserializer, Serializer, de::Error};

    pub fn serialize<S: Serializer>(bytes: &[u8], s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&STANDARD.encode(bytes))
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<u8>, D::Error> {
        let text = String::deserialize(d)?;
        STANDARD
            .decode(text)
            .map_err(|e| D::Error::custom(format!("rapier state: not base64: {e}")))
    }
}
