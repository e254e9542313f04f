//! The robot's collision boxes where they are now, for drawing the simulated robot.

use super::World;
use crate::convert::{iso, vec3};
use crate::model::ColliderKind;
use nalgebra::{Isometry3, Vector3};

/// One link's collision box in the world frame (the model bounds each URDF link by a box).
#[derive(Clone, Debug, PartialEq)]
pub struct LinkBox {
    /// The URDF link (`torso`, `l_foot`, …).
    pub link: String,
    /// The simulated body the link belongs to; 0 is the torso with everything welded to it.
    pub body: usize,
    /// Half the box's size along its own axes (m).
    pub half_extents: Vector3<f64>,
    /// The box's centre and orientation in the world.
    pub pose: Isometry3<f64>,
}

impl World {
    /// Every link box of the robot at the current state, bodies in model order (the torso
    /// first); the cleat spheres under the feet are left out.
    pub fn link_boxes(&self) -> Vec<LinkBox> {
        let mut boxes = Vec::new();
        for (body, (spec, &handle)) in self.model.bodies.iter().zip(&self.bodies).enumerate() {
            let position = *self.physics.bodies[handle].position();
            for collider in spec
                .colliders
                .iter()
                .filter(|c| c.kind == ColliderKind::Link)
            {
                let Some(cuboid) = collider.shape.as_cuboid() else {
                    continue;
                };
                boxes.push(LinkBox {
                    link: collider.link.clone(),
                    body,
                    half_extents: vec3(cuboid.half_extents),
                    pose: iso(&(position * collider.pose)),
                });
            }
        }
        boxes
    }
}

#[cfg(test)]
mod tests {
    use crate::{World, WorldConfig};

    #[test]
    fn link_boxes_stand_on_the_ground_and_the_torso_box_moves_with_the_torso() {
        let mut world = World::new(WorldConfig::default()).unwrap();
        let boxes = world.link_boxes();
        assert!(boxes.len() >= 13, "{} boxes", boxes.len());
        let torso = boxes
            .iter()
            .find(|b| b.link == "torso")
            .expect("a torso box");
        assert_eq!(torso.body, 0);
        // Standing: the lowest box corner is just above the ground (the cleats are below it),
        // the highest one (the head) near the robot's 0.8 m.
        let corner_z = |b: &super::LinkBox, sign: f64| {
            let r = b.pose.rotation.to_rotation_matrix();
            b.pose.translation.z + sign * r.matrix().row(2).transpose().abs().dot(&b.half_extents)
        };
        let lowest = boxes
            .iter()
            .map(|b| corner_z(b, -1.0))
            .fold(f64::MAX, f64::min);
        let highest = boxes
            .iter()
            .map(|b| corner_z(b, 1.0))
            .fold(f64::MIN, f64::max);
        assert!((0.0..0.03).contains(&lowest), "lowest corner {lowest}");
        assert!((0.6..0.9).contains(&highest), "highest corner {highest}");

        // The torso box keeps its offset in the torso frame while the robot moves.
        let offset = |world: &World| {
            let base = world.sensors().base_pose;
            let torso = world
                .link_boxes()
                .into_iter()
                .find(|b| b.link == "torso")
                .unwrap();
            base.inverse() * torso.pose
        };
        let before = offset(&world);
        world.push(nalgebra::Vector3::new(3.0, 0.0, 0.0)).unwrap();
        world.step_for(0.3);
        let after = offset(&world);
        assert!((before.translation.vector - after.translation.vector).norm() < 1e-4);
        assert!(
            world.sensors().base_pose.translation.x > 0.01,
            "the push moved the robot"
        );
    }
}
