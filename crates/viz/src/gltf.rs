//! A filmed footstep3d episode as an animated glTF binary (`.glb`), which 3D viewers (Blender,
//! three.js and Babylon.js viewers, Windows 3D Viewer, …) open and play: every link box of the
//! robot as a node moving with the simulation, the ball likewise, the footprints appearing as
//! each step ends, the goal, obstacles and ground standing still.
//!
//! One node per link box, named after its URDF link; the animation "episode" has one key per
//! film frame (linear between frames, footprints stepped). The scene is z-up like the
//! simulation, under a root node that turns it to glTF's y-up.

use crate::{PlotError, Result, finish, partial_path};
use env::evaluation::film::Film;
use env::footstep::scenario::BALL_RADIUS;
use env::footstep3d::OBSTACLE_HEIGHT;
use gltf::json;
use json::validation::Checked::Valid;
use json::validation::USize64;
use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use std::borrow::Cow;
use std::collections::BTreeMap;
use std::path::Path;
use walk::Pose2;

/// The animation's name.
pub const ANIMATION: &str = "episode";

/// The glTF document being built and its binary buffer.
struct Builder {
    root: json::Root,
    bin: Vec<u8>,
}

/// A mesh's vertices (position, normal) and triangles.
struct MeshData {
    positions: Vec<[f32; 3]>,
    normals: Vec<[f32; 3]>,
    indices: Vec<u16>,
}

impl Builder {
    /// Appends `bytes` (padded to 4) as a buffer view for `target` (vertices, indices, or
    /// `None` for animation keys) and returns it.
    fn view(
        &mut self,
        bytes: &[u8],
        target: Option<json::buffer::Target>,
    ) -> json::Index<json::buffer::View> {
        let offset = self.bin.len();
        self.bin.extend_from_slice(bytes);
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        self.root.push(json::buffer::View {
            buffer: json::Index::new(0),
            byte_length: USize64::from(bytes.len()),
            byte_offset: Some(USize64::from(offset)),
            byte_stride: None,
            extensions: None,
            extras: Default::default(),
            name: None,
            target: target.map(Valid),
        })
    }

    /// An accessor of f32 values, `width` per element (1 scalar, 3 vec3, 4 vec4), with its
    /// bounds if `bounds`, in a view for `target`.
    fn floats(
        &mut self,
        values: &[f32],
        width: usize,
        bounds: bool,
        target: Option<json::buffer::Target>,
    ) -> json::Index<json::Accessor> {
        let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        let view = self.view(&bytes, target);
        let type_ = match width {
            1 => json::accessor::Type::Scalar,
            3 => json::accessor::Type::Vec3,
            _ => json::accessor::Type::Vec4,
        };
        let (min, max) = if bounds {
            let column = |k: usize, f: fn(f32, f32) -> f32, start: f32| {
                values.iter().skip(k).step_by(width).copied().fold(start, f)
            };
            let min: Vec<f32> = (0..width).map(|k| column(k, f32::min, f32::MAX)).collect();
            let max: Vec<f32> = (0..width).map(|k| column(k, f32::max, f32::MIN)).collect();
            (Some(json::Value::from(min)), Some(json::Value::from(max)))
        } else {
            (None, None)
        };
        self.root.push(json::Accessor {
            buffer_view: Some(view),
            byte_offset: None,
            count: USize64::from(values.len() / width),
            component_type: Valid(json::accessor::GenericComponentType(
                json::accessor::ComponentType::F32,
            )),
            extensions: None,
            extras: Default::default(),
            type_: Valid(type_),
            min,
            max,
            name: None,
            normalized: false,
            sparse: None,
        })
    }

    /// A mesh of one primitive with `material`.
    fn mesh(
        &mut self,
        data: &MeshData,
        material: json::Index<json::Material>,
    ) -> json::Index<json::Mesh> {
        let flat = |v: &[[f32; 3]]| v.iter().flatten().copied().collect::<Vec<f32>>();
        let vertices = Some(json::buffer::Target::ArrayBuffer);
        let positions = self.floats(&flat(&data.positions), 3, true, vertices);
        let normals = self.floats(&flat(&data.normals), 3, false, vertices);
        let bytes: Vec<u8> = data.indices.iter().flat_map(|i| i.to_le_bytes()).collect();
        let view = self.view(&bytes, Some(json::buffer::Target::ElementArrayBuffer));
        let indices = self.root.push(json::Accessor {
            buffer_view: Some(view),
            byte_offset: None,
            count: USize64::from(data.indices.len()),
            component_type: Valid(json::accessor::GenericComponentType(
                json::accessor::ComponentType::U16,
            )),
            extensions: None,
            extras: Default::default(),
            type_: Valid(json::accessor::Type::Scalar),
            min: None,
            max: None,
            name: None,
            normalized: false,
            sparse: None,
        });
        let attributes = BTreeMap::from([
            (Valid(json::mesh::Semantic::Positions), positions),
            (Valid(json::mesh::Semantic::Normals), normals),
        ]);
        self.root.push(json::Mesh {
            extensions: None,
            extras: Default::default(),
            name: None,
            primitives: vec![json::mesh::Primitive {
                attributes,
                extensions: None,
                extras: Default::default(),
                indices: Some(indices),
                material: Some(material),
                mode: Valid(json::mesh::Mode::Triangles),
                targets: None,
            }],
            weights: None,
        })
    }

    /// A matte material of colour `rgba` (translucent if alpha < 1).
    fn material(&mut self, name: &str, rgba: [f32; 4]) -> json::Index<json::Material> {
        let mut material = json::Material {
            name: Some(name.into()),
            ..Default::default()
        };
        material.pbr_metallic_roughness.base_color_factor =
            json::material::PbrBaseColorFactor(rgba);
        material.pbr_metallic_roughness.metallic_factor = json::material::StrengthFactor(0.0);
        material.pbr_metallic_roughness.roughness_factor = json::material::StrengthFactor(0.8);
        if rgba[3] < 1.0 {
            material.alpha_mode = Valid(json::material::AlphaMode::Blend);
        }
        self.root.push(material)
    }

    /// A node showing `mesh` at `pose` scaled by `scale`.
    fn node(
        &mut self,
        name: &str,
        mesh: json::Index<json::Mesh>,
        pose: &Isometry3<f64>,
        scale: [f32; 3],
    ) -> json::Index<json::Node> {
        self.root.push(json::Node {
            name: Some(name.into()),
            mesh: Some(mesh),
            translation: Some(translation(pose)),
            rotation: Some(json::scene::UnitQuaternion(rotation(pose))),
            scale: Some(scale),
            ..Default::default()
        })
    }
}

fn translation(pose: &Isometry3<f64>) -> [f32; 3] {
    let t = pose.translation.vector;
    [t.x as f32, t.y as f32, t.z as f32]
}

/// glTF's quaternion order: x, y, z, w.
fn rotation(pose: &Isometry3<f64>) -> [f32; 4] {
    let q = pose.rotation.coords;
    [q.x as f32, q.y as f32, q.z as f32, q.w as f32]
}

/// A unit cube centred on the origin, with flat normals.
fn cube() -> MeshData {
    let mut data = MeshData {
        positions: Vec::new(),
        normals: Vec::new(),
        indices: Vec::new(),
    };
    for axis in 0..3 {
        for sign in [-1.0f32, 1.0] {
            let mut n = [0.0; 3];
            n[axis] = sign;
            let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
            let base = data.positions.len() as u16;
            for (a, b) in [(-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5)] {
                let mut p = [0.0; 3];
                p[axis] = 0.5 * sign;
                p[u] = a;
                p[v] = b;
                data.positions.push(p);
                data.normals.push(n);
            }
            let quad = if sign > 0.0 {
                [0, 1, 2, 0, 2, 3]
            } else {
                [0, 2, 1, 0, 3, 2]
            };
            data.indices.extend(quad.iter().map(|i| base + i));
        }
    }
    data
}

/// An upright cylinder of radius 1 and height 1 standing on the origin (16 sides, no caps
/// below), with smooth side normals.
fn cylinder() -> MeshData {
    const SIDES: u16 = 16;
    let mut data = MeshData {
        positions: Vec::new(),
        normals: Vec::new(),
        indices: Vec::new(),
    };
    for k in 0..=SIDES {
        let (s, c) = (std::f32::consts::TAU * f32::from(k) / f32::from(SIDES)).sin_cos();
        for z in [0.0, 1.0] {
            data.positions.push([c, s, z]);
            data.normals.push([c, s, 0.0]);
        }
    }
    for k in 0..SIDES {
        let i = 2 * k;
        data.indices.extend([i, i + 2, i + 3, i, i + 3, i + 1]);
    }
    let centre = data.positions.len() as u16;
    data.positions.push([0.0, 0.0, 1.0]);
    data.normals.push([0.0, 0.0, 1.0]);
    for k in 0..=SIDES {
        let (s, c) = (std::f32::consts::TAU * f32::from(k) / f32::from(SIDES)).sin_cos();
        data.positions.push([c, s, 1.0]);
        data.normals.push([0.0, 0.0, 1.0]);
    }
    for k in 0..SIDES {
        data.indices
            .extend([centre, centre + 1 + k, centre + 2 + k]);
    }
    data
}

/// A unit sphere (8 × 12 quads).
fn sphere() -> MeshData {
    let (rings, segments) = (8u16, 12u16);
    let mut data = MeshData {
        positions: Vec::new(),
        normals: Vec::new(),
        indices: Vec::new(),
    };
    for r in 0..=rings {
        let polar = std::f32::consts::PI * f32::from(r) / f32::from(rings);
        for s in 0..=segments {
            let azimuth = std::f32::consts::TAU * f32::from(s) / f32::from(segments);
            let p = [
                polar.sin() * azimuth.cos(),
                polar.sin() * azimuth.sin(),
                polar.cos(),
            ];
            data.positions.push(p);
            data.normals.push(p);
        }
    }
    let row = segments + 1;
    for r in 0..rings {
        for s in 0..segments {
            let i = r * row + s;
            data.indices
                .extend([i, i + row, i + 1, i + 1, i + row, i + row + 1]);
        }
    }
    data
}

/// A ground pose as a flat isometry at height `z`.
fn ground_pose(pose: &Pose2, z: f64) -> Isometry3<f64> {
    Isometry3::new(Vector3::new(pose.x, pose.y, z), Vector3::z() * pose.theta)
}

/// Writes `film` as an animated glTF binary at `out` (atomically).
pub fn write_glb(film: &Film, out: &Path) -> Result<()> {
    let first = film
        .frames
        .first()
        .ok_or_else(|| PlotError::Input("the film has no frames".into()))?;
    let mut b = Builder {
        root: json::Root::default(),
        bin: Vec::new(),
    };
    b.root.asset.generator = Some("footstep-rl".into());
    let cube_mesh = cube();
    let torso = b.material("torso", [0.90, 0.47, 0.08, 1.0]);
    let link = b.material("link", [0.35, 0.47, 0.67, 1.0]);
    let foot = b.material("foot", [0.24, 0.27, 0.35, 1.0]);
    let meshes = [
        b.mesh(&cube_mesh, torso),
        b.mesh(&cube_mesh, link),
        b.mesh(&cube_mesh, foot),
    ];
    let mut children = Vec::new();
    let mut robot = Vec::new();
    for (k, lb) in first.boxes.iter().enumerate() {
        let mesh = match lb.link.as_str() {
            "torso" => meshes[0],
            l if l.ends_with("foot") => meshes[2],
            _ => meshes[1],
        };
        let h = lb.half_extents;
        let scale = [2.0 * h.x as f32, 2.0 * h.y as f32, 2.0 * h.z as f32];
        let node = b.node(&lb.link, mesh, &lb.pose, scale);
        robot.push((k, node));
        children.push(node);
    }
    children.extend(static_nodes(&mut b, film, &cube_mesh));
    let ball = ball_node(&mut b, film);
    children.extend(ball);
    let (footprints, footprint_channels) = footprints(&mut b, film, &cube_mesh);
    children.extend(footprints);
    animate(&mut b, film, &robot, ball, footprint_channels);

    let turn = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), -std::f64::consts::FRAC_PI_2);
    let q = turn.coords;
    let root = b.root.push(json::Node {
        name: Some("world (z up)".into()),
        rotation: Some(json::scene::UnitQuaternion([
            q.x as f32, q.y as f32, q.z as f32, q.w as f32,
        ])),
        children: Some(children),
        ..Default::default()
    });
    let scene = b.root.push(json::Scene {
        extensions: None,
        extras: Default::default(),
        name: Some("episode".into()),
        nodes: vec![root],
    });
    b.root.scene = Some(scene);
    write_binary(b, out)
}

/// The document and its buffer as a glTF binary at `out` (atomically).
fn write_binary(mut b: Builder, out: &Path) -> Result<()> {
    b.root.push(json::Buffer {
        byte_length: USize64::from(b.bin.len()),
        extensions: None,
        extras: Default::default(),
        name: None,
        uri: None,
    });
    let text = json::serialize::to_string(&b.root).map_err(|e| PlotError::Draw(e.to_string()))?;
    let glb = gltf::binary::Glb {
        header: gltf::binary::Header {
            magic: *b"glTF",
            version: 2,
            length: 0,
        },
        json: Cow::Owned(text.into_bytes()),
        bin: Some(Cow::Owned(b.bin)),
    };
    let bytes = glb.to_vec().map_err(|e| PlotError::Draw(e.to_string()))?;
    let tmp = partial_path(out, "glb")?;
    std::fs::write(&tmp, bytes).map_err(|e| PlotError::Write {
        path: out.to_path_buf(),
        message: e.to_string(),
    })?;
    finish(&tmp, out)
}

/// Ground, goal and obstacles.
fn static_nodes(
    b: &mut Builder,
    film: &Film,
    cube_mesh: &MeshData,
) -> Vec<json::Index<json::Node>> {
    let ground = b.material("ground", [0.85, 0.85, 0.85, 1.0]);
    let goal = b.material("goal", [0.17, 0.63, 0.17, 1.0]);
    let ground_mesh = b.mesh(cube_mesh, ground);
    let goal_mesh = b.mesh(cube_mesh, goal);
    let g = film.scenario.goal;
    let (lo, hi) = film.trace.poses.iter().chain([&g]).fold(
        ((f64::MAX, f64::MAX), (f64::MIN, f64::MIN)),
        |(lo, hi), p| {
            (
                (lo.0.min(p.x), lo.1.min(p.y)),
                (hi.0.max(p.x), hi.1.max(p.y)),
            )
        },
    );
    let centre = Pose2::new((lo.0 + hi.0) / 2.0, (lo.1 + hi.1) / 2.0, 0.0);
    let size = [(hi.0 - lo.0 + 3.0) as f32, (hi.1 - lo.1 + 3.0) as f32, 0.01];
    let mut nodes = vec![b.node("ground", ground_mesh, &ground_pose(&centre, -0.005), size)];
    let (s, c) = g.theta.sin_cos();
    let arrow = Pose2::new(g.x + 0.125 * c, g.y + 0.125 * s, g.theta);
    nodes.push(b.node(
        "goal",
        goal_mesh,
        &ground_pose(&arrow, 0.003),
        [0.25, 0.04, 0.006],
    ));
    if film.scenario.obstacles.is_empty() {
        return nodes;
    }
    let obstacle = b.material("obstacle", [0.5, 0.5, 0.5, 0.4]);
    let cylinder_mesh = b.mesh(&cylinder(), obstacle);
    for (k, o) in film.scenario.obstacles.iter().enumerate() {
        let pose = Isometry3::translation(o.x, o.y, 0.0);
        let scale = [o.radius as f32, o.radius as f32, OBSTACLE_HEIGHT as f32];
        nodes.push(b.node(&format!("obstacle {k}"), cylinder_mesh, &pose, scale));
    }
    nodes
}

/// The ball, if the scenario has one.
fn ball_node(b: &mut Builder, film: &Film) -> Option<json::Index<json::Node>> {
    let start = film.frames[0].ball?;
    let white = b.material("ball", [0.97, 0.97, 0.97, 1.0]);
    let mesh = b.mesh(&sphere(), white);
    let r = BALL_RADIUS as f32;
    Some(b.node(
        "ball",
        mesh,
        &Isometry3::translation(start.x, start.y, start.z),
        [r, r, r],
    ))
}

/// A sampler's keys on the channels of one animation: (node, property, interpolation, input, output).
type ChannelSpec = (
    json::Index<json::Node>,
    json::animation::Property,
    json::animation::Interpolation,
    json::Index<json::Accessor>,
    json::Index<json::Accessor>,
);

/// Footprints of both feet after every step, hidden (scale 0) until that step ends.
fn footprints(
    b: &mut Builder,
    film: &Film,
    cube_mesh: &MeshData,
) -> (Vec<json::Index<json::Node>>, Vec<ChannelSpec>) {
    let left = b.material("left footprint", [0.12, 0.47, 0.71, 1.0]);
    let right = b.material("right footprint", [0.84, 0.15, 0.16, 1.0]);
    let meshes = [b.mesh(cube_mesh, left), b.mesh(cube_mesh, right)];
    let (mut nodes, mut channels) = (Vec::new(), Vec::new());
    for (step, feet) in film.trace.feet.iter().enumerate().skip(1) {
        // The step ends at its last frame.
        let Some(end) = film.frame_steps.iter().rposition(|&s| s as usize == step) else {
            continue;
        };
        let appear = film.frames[end].time as f32;
        let times = b.floats(&[0.0, appear], 1, true, None);
        let scales = b.floats(&[0.0, 0.0, 0.0, 1.0, 1.0, 1.0], 3, false, None);
        for (k, pose) in [feet.left, feet.right].iter().enumerate() {
            let name = format!("step {step} {}", ["left", "right"][k]);
            let node = b.node(
                &name,
                meshes[k],
                &ground_pose(pose, 0.002),
                [0.18, 0.106, 0.004],
            );
            channels.push((
                node,
                json::animation::Property::Scale,
                json::animation::Interpolation::Step,
                times,
                scales,
            ));
            nodes.push(node);
        }
    }
    (nodes, channels)
}

/// The animation: every robot box and the ball keyed at every frame, and the footprints.
fn animate(
    b: &mut Builder,
    film: &Film,
    robot: &[(usize, json::Index<json::Node>)],
    ball: Option<json::Index<json::Node>>,
    mut channels: Vec<ChannelSpec>,
) {
    let times: Vec<f32> = film.frames.iter().map(|f| f.time as f32).collect();
    let input = b.floats(&times, 1, true, None);
    let linear = json::animation::Interpolation::Linear;
    for &(k, node) in robot {
        // A blown-up simulation has non-finite poses: hold the last finite one.
        let mut last = film.frames[0].boxes[k].pose;
        let (mut t, mut r) = (Vec::new(), Vec::new());
        for frame in &film.frames {
            let pose = frame.boxes[k].pose;
            if pose
                .translation
                .vector
                .iter()
                .chain(pose.rotation.coords.iter())
                .all(|v| v.is_finite())
            {
                last = pose;
            }
            t.extend(translation(&last));
            r.extend(rotation(&last));
        }
        let (t, r) = (b.floats(&t, 3, false, None), b.floats(&r, 4, false, None));
        channels.push((
            node,
            json::animation::Property::Translation,
            linear,
            input,
            t,
        ));
        channels.push((node, json::animation::Property::Rotation, linear, input, r));
    }
    if let Some(node) = ball {
        let mut last = film.frames[0].ball.unwrap_or_default();
        let mut t = Vec::new();
        for frame in &film.frames {
            if let Some(p) = frame.ball.filter(|p| p.iter().all(|v| v.is_finite())) {
                last = p;
            }
            t.extend([last.x as f32, last.y as f32, last.z as f32]);
        }
        let t = b.floats(&t, 3, false, None);
        channels.push((
            node,
            json::animation::Property::Translation,
            linear,
            input,
            t,
        ));
    }
    b.root.push(animation_of(channels));
}

/// The animation with one sampler per channel.
fn animation_of(channels: Vec<ChannelSpec>) -> json::Animation {
    let mut animation = json::Animation {
        extensions: None,
        extras: Default::default(),
        channels: Vec::new(),
        name: Some(ANIMATION.into()),
        samplers: Vec::new(),
    };
    for (node, path, interpolation, input, output) in channels {
        let sampler = json::Index::new(animation.samplers.len() as u32);
        animation.samplers.push(json::animation::Sampler {
            extensions: None,
            extras: Default::default(),
            input,
            interpolation: Valid(interpolation),
            output,
        });
        animation.channels.push(json::animation::Channel {
            sampler,
            target: json::animation::Target {
                extensions: None,
                extras: Default::default(),
                node,
                path: Valid(path),
            },
            extensions: None,
            extras: Default::default(),
        });
    }
    animation
}
