//! Errors of this crate.

/// What went wrong building or driving a [`crate::World`].
#[derive(Debug, thiserror::Error)]
pub enum PhysicsError {
    /// The shipped robot description could not be read or has an unexpected structure.
    #[error("robot description: {0}")]
    Urdf(String),
    /// A joint name that is not one of [`crate::JOINT_NAMES`].
    #[error("unknown joint {0:?}: expected one of the URDF joint names in physics::JOINT_NAMES")]
    UnknownJoint(String),
    /// A joint index outside `0..20`.
    #[error("joint index {0} is out of range: expected 0..20 (physics::JOINT_NAMES order)")]
    JointIndex(usize),
    /// A non-finite servo target.
    #[error("servo target for {joint} is {angle}: must be a finite angle in rad")]
    InvalidTarget {
        /// The joint's URDF name.
        joint: &'static str,
        /// The rejected angle.
        angle: f64,
    },
    /// A configuration field out of range (the message names field, value and allowed range).
    #[error("invalid world configuration: {0}")]
    InvalidConfig(String),
    /// A scene or start pose that cannot be simulated.
    #[error("invalid scene: {0}")]
    InvalidScene(String),
    /// A [`crate::WorldSnapshot`] that cannot be taken or restored (another configuration, or
    /// damaged data); the message says which.
    #[error("world snapshot: {0}")]
    Snapshot(String),
    /// The benchmark could not set up its thread pool, or the simulation blew up in it.
    #[error("benchmark: {0}")]
    Bench(String),
}
