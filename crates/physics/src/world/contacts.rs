//! How an obstacle meets a body that starts inside it, and whether the robot touches one.
//!
//! The thesis' scenario generator (§5.1) keeps obstacles 0.1 m from the start and the goal,
//! the 2D model's robot radius, but the simulated robot's arms reach 0.15 m to the side: a
//! robot may start with an arm or its back several centimetres inside an obstacle, and a ball
//! inside one. rapier pushes penetrating bodies apart, at up to 3 m/s: a robot that started
//! 9 cm deep in an obstacle was shot 0.46 m away within its first double step and fell,
//! whatever it did. No real obstacle stands inside a robot. So a part that starts inside an
//! obstacle passes through it until the two have come apart; from then on they collide as
//! any other pair does. Everything else collides from the first step.

use super::World;
use super::build::{OBSTACLE, ROBOT};
use rapier3d::parry::query::intersection_test;
use rapier3d::prelude::{
    ActiveHooks, ColliderHandle, ColliderSet, PairFilterContext, PhysicsHooks, SolverFlags,
};
use serde::{Deserialize, Serialize};

impl World {
    /// Whether a part of the robot pushed on an obstacle in the last step: a contact on
    /// which the solver applied an impulse (contacts it only watched, a few millimetres apart,
    /// do not count). The ball's contacts do not count, nor a part passing out of an obstacle
    /// it started inside.
    pub fn robot_touches_obstacle(&self) -> bool {
        let colliders = &self.physics.colliders;
        let member = |h: ColliderHandle, group| {
            colliders
                .get(h)
                .is_some_and(|c| c.collision_groups().memberships.intersects(group))
        };
        self.physics.contact_pairs().any(|pair| {
            let (a, b) = (pair.collider1, pair.collider2);
            ((member(a, ROBOT) && member(b, OBSTACLE)) || (member(a, OBSTACLE) && member(b, ROBOT)))
                && pair.total_impulse_magnitude() > 0.0
        })
    }
}

/// The pairs (an obstacle's collider, a robot part's or the ball's) that intersected when the
/// world was built and have not come apart since. [`World::step`](super::World::step) runs
/// it as the physics hooks; only the obstacles of such pairs ask for them, so a world where
/// nothing starts inside an obstacle steps exactly as without hooks.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub(super) struct StartOverlaps(Vec<[ColliderHandle; 2]>);

impl StartOverlaps {
    /// The pairs of `obstacles` and `others` that intersect where the colliders stand; the
    /// obstacles among them get the contact-pair filter
    /// ([`ActiveHooks::FILTER_CONTACT_PAIRS`]) that lets them pass.
    pub(super) fn find(
        colliders: &mut ColliderSet,
        obstacles: &[ColliderHandle],
        others: &[ColliderHandle],
    ) -> Self {
        let pairs: Vec<_> = obstacles
            .iter()
            .flat_map(|&o| others.iter().map(move |&c| [o, c]))
            .filter(|&pair| intersect(colliders, pair))
            .collect();
        for &[obstacle, _] in &pairs {
            colliders[obstacle].set_active_hooks(ActiveHooks::FILTER_CONTACT_PAIRS);
        }
        StartOverlaps(pairs)
    }

    /// Forgets the pairs that no longer intersect: they collide from the next step on.
    pub(super) fn forget_separated(&mut self, colliders: &ColliderSet) {
        self.0.retain(|&pair| intersect(colliders, pair));
    }

    /// Whether no pair passes through the other any more.
    pub(super) fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

/// Whether the two colliders intersect (a missing one, or shapes parry cannot test, count as
/// apart).
fn intersect(colliders: &ColliderSet, [a, b]: [ColliderHandle; 2]) -> bool {
    let (Some(a), Some(b)) = (colliders.get(a), colliders.get(b)) else {
        return false;
    };
    intersection_test(a.position(), a.shape(), b.position(), b.shape())
        .is_ok_and(|hit| hit.intersecting)
}

impl PhysicsHooks for StartOverlaps {
    fn filter_contact_pair(&self, context: &PairFilterContext) -> Option<SolverFlags> {
        let (a, b) = (context.collider1, context.collider2);
        let passing = self
            .0
            .iter()
            .any(|&[o, c]| (o == a && c == b) || (o == b && c == a));
        (!passing).then_some(SolverFlags::COMPUTE_RIGID_IMPULSES)
    }
}

#[cfg(test)]
mod tests {
    use rapier3d::math::{Pose, Vector};
    use rapier3d::prelude::{ColliderBuilder, RigidBodySet};

    use super::*;

    #[test]
    fn a_pair_passes_through_until_it_has_come_apart() {
        let mut colliders = ColliderSet::new();
        let mut ball = |x: f32| {
            colliders.insert(ColliderBuilder::ball(0.1).translation(Vector::new(x, 0.0, 0.0)))
        };
        let (obstacle, inside, apart) = (ball(0.0), ball(0.15), ball(0.5));
        let mut overlaps = StartOverlaps::find(&mut colliders, &[obstacle], &[inside, apart]);
        assert_eq!(overlaps, StartOverlaps(vec![[obstacle, inside]]));
        assert_eq!(
            colliders[obstacle].active_hooks(),
            ActiveHooks::FILTER_CONTACT_PAIRS
        );
        assert!(colliders[apart].active_hooks().is_empty());
        let bodies = RigidBodySet::new();
        let solves =
            |overlaps: &StartOverlaps, colliders: &ColliderSet, pair: [ColliderHandle; 2]| {
                overlaps.filter_contact_pair(&PairFilterContext {
                    bodies: &bodies,
                    colliders,
                    collider1: pair[0],
                    collider2: pair[1],
                    rigid_body1: None,
                    rigid_body2: None,
                })
            };
        assert_eq!(solves(&overlaps, &colliders, [inside, obstacle]), None);
        assert!(solves(&overlaps, &colliders, [obstacle, apart]).is_some());
        // Still touching at 0.19 m: still passing; apart at 0.21 m: colliding from then on.
        colliders[inside].set_position(Pose::translation(0.19, 0.0, 0.0));
        overlaps.forget_separated(&colliders);
        assert_eq!(solves(&overlaps, &colliders, [obstacle, inside]), None);
        colliders[inside].set_position(Pose::translation(0.21, 0.0, 0.0));
        overlaps.forget_separated(&colliders);
        assert!(overlaps.is_empty());
        assert!(solves(&overlaps, &colliders, [obstacle, inside]).is_some());
    }
}
