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
