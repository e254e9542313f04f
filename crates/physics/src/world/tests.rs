//! Tests of the blow-up checks of [`World::step`](super::World::step).

use super::*;

/// Sets the torso's generalised linear velocity (multibody root dofs 0..3) to `v` along x.
fn kick(world: &mut World, v: Real) {
    let JointHandles::Multibody(handles) = &world.joints else {
        panic!("default world uses multibody joints");
    };
    let (mb, _) = world.physics.multibody_joints.get_mut(handles[0]).unwrap();
    mb.generalized_velocity_mut()[0] = v;
}

/// With one solver iteration too: rapier then leaves the link bodies' velocities a whole step
/// behind, and only the multibody's own velocities show the kick in time.
#[test]
fn absurd_or_non_finite_states_are_reported_and_reset_clears_them() {
    for solver_iterations in [2, 1] {
        let mut world = World::new(WorldConfig {
            solver_iterations,
            ..WorldConfig::default()
        })
        .unwrap();
        assert_eq!(world.step(), StepOutcome::Ok);
        kick(&mut world, 500.0);
        let StepOutcome::BlownUp(b) = world.step() else {
            panic!("500 m/s went unnoticed ({solver_iterations} iterations)");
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
            panic!("NaN went unnoticed ({solver_iterations} iterations)");
        };
        assert!(b.reason.contains("non-finite"), "{b:?}");
    }
}

/// The torso's velocity in the sensors is the one at the end of the step: a push shows in the
/// step it acts, with one solver iteration as with two (rapier's link bodies would still hold
/// the velocity from before the push).
#[test]
fn sensed_torso_velocity_is_current() {
    for solver_iterations in [2, 1] {
        let mut world = World::new(WorldConfig {
            solver_iterations,
            ..WorldConfig::default()
        })
        .unwrap();
        assert_eq!(world.step(), StepOutcome::Ok);
        let before = world.sensors().base_linear_velocity.x;
        world.push(Vector3::new(12.0, 0.0, 0.0)).unwrap();
        assert_eq!(world.step(), StepOutcome::Ok);
        let after = world.sensors().base_linear_velocity.x;
        assert!(
            after - before > 1.0,
            "{solver_iterations} iterations: {before} -> {after} m/s"
        );
    }
}
