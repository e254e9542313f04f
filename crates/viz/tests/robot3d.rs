//! A filmed footstep3d episode as a GIF has one frame per film frame, each shown for the film's
//! frame interval, and draws the torso where the simulated torso is; the glTF scene keys the
//! same poses at the same times.

use env::evaluation::film::{Film, film_episode};
use env::evaluation::{Controller, Percept};
use env::{EnvConfig, EnvName, ScenarioSet};
use nalgebra::Point3;
use viz::robot3d::{Camera, TORSO, View, draw_film_gif, render_frame};
use walk::Pose2;

/// Walks forward with both feet.
struct Forward;

impl Controller for Forward {
    fn act(&mut self, _percepts: &[Percept<'_>], actions: &mut [f32]) {
        for a in actions.chunks_mut(6) {
            a.copy_from_slice(&[0.5, 0.0, 0.0, 0.5, 0.0, 0.0]);
        }
    }
}

/// Six double steps towards a goal 2 m ahead, a frame every 40 ms.
fn film() -> Film {
    let mut set = ScenarioSet::generate(1, 2, false);
    set.scenarios[0].goal = Pose2::new(2.0, 0.0, 0.0);
    let config = EnvConfig::new(EnvName::Footstep3d, false, false).with_max_steps(6);
    film_episode(&config, &set, 0, 0, &mut Forward, 0.04).unwrap()
}

/// The torso box's centre in frame `k`.
fn torso(film: &Film, k: usize) -> Point3<f64> {
    let b = film.frames[k]
        .boxes
        .iter()
        .find(|b| b.link == "torso")
        .unwrap();
    Point3::from(b.pose.translation.vector)
}

/// The torso box's corners in frame `k`.
fn torso_corners(film: &Film, k: usize) -> Vec<Point3<f64>> {
    let b = film.frames[k]
        .boxes
        .iter()
        .find(|b| b.link == "torso")
        .unwrap();
    let h = b.half_extents;
    (0..8)
        .map(|i| {
            let s = |bit: usize| if i & bit == 0 { -1.0 } else { 1.0 };
            b.pose * Point3::new(s(1) * h.x, s(2) * h.y, s(4) * h.z)
        })
        .collect()
}

/// The convex hull of `points`, counter-clockwise in (x, y) (Andrew's monotone chain).
fn convex_hull(mut points: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    points.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| {
        (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
    };
    let mut hull: Vec<(f64, f64)> = Vec::new();
    for pass in 0..2 {
        let start = hull.len();
        let ordered: Vec<_> = if pass == 0 {
            points.clone()
        } else {
            points.iter().rev().copied().collect()
        };
        for p in ordered {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
            {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

/// How far `p` lies outside the convex polygon `hull` (0 inside).
fn distance_outside(hull: &[(f64, f64)], p: (f64, f64)) -> f64 {
    let mut worst = 0.0f64;
    for i in 0..hull.len() {
        let (a, b) = (hull[i], hull[(i + 1) % hull.len()]);
        let (ex, ey) = (b.0 - a.0, b.1 - a.1);
        // Outward distance from the edge's line (counter-clockwise: outside is on the right).
        let d = ((p.0 - a.0) * ey - (p.1 - a.1) * ex) / ex.hypot(ey);
        worst = worst.max(d);
    }
    worst
}

/// The area of a convex polygon.
fn polygon_area(hull: &[(f64, f64)]) -> f64 {
    let n = hull.len();
    (0..n)
        .map(|i| hull[i].0 * hull[(i + 1) % n].1 - hull[(i + 1) % n].0 * hull[i].1)
        .sum::<f64>()
        .abs()
        / 2.0
}

/// Whether a decoded pixel has the torso's colour: [`TORSO`] shaded by a factor of 0.5 to 1,
/// give or take the GIF palette's rounding.
fn is_torso(p: &[u8]) -> bool {
    let [r, g, b] = [p[0], p[1], p[2]].map(f64::from);
    let k = r / f64::from(TORSO.0);
    (0.5..=1.05).contains(&k)
        && (g - k * f64::from(TORSO.1)).abs() < 18.0
        && (b - k * f64::from(TORSO.2)).abs() < 18.0
}

/// Checks that the torso-coloured pixels of frame `k` (`channels` bytes per pixel, 480 wide)
/// are where the simulated torso box projects to, and returns that place. Arms and head may
/// hide part of the torso, never move it: inside its outline (give or take the 2 px of
/// rounding corners to pixels) the torso's pixels fill much of it, and next to it there are
/// none, but for a fraction `strays` of them that a GIF's palette makes when it gives other
/// pixels (a footprint's red edge) a colour near the torso's.
fn check_torso(
    film: &Film,
    camera: &Camera,
    k: usize,
    image: &[u8],
    channels: usize,
    strays: f64,
) -> (f64, f64) {
    let what = format!("frame {k}");
    let pixels: Vec<(f64, f64)> = (image.chunks(channels).enumerate())
        .filter(|(_, p)| is_torso(p))
        .map(|(i, _)| ((i % 480) as f64 + 0.5, (i / 480) as f64 + 0.5))
        .collect();
    let outline: Vec<(f64, f64)> = torso_corners(film, k)
        .iter()
        .map(|c| camera.project(c))
        .collect();
    let hull = convex_hull(outline);
    let distances: Vec<f64> = pixels.iter().map(|&p| distance_outside(&hull, p)).collect();
    let inside = distances.iter().filter(|&&d| d < 2.5).count();
    let beside = distances
        .iter()
        .filter(|&&d| (2.5..25.0).contains(&d))
        .count();
    assert!(
        beside as f64 <= strays * pixels.len() as f64,
        "{what}: {beside} of {} torso pixels beside the torso",
        pixels.len()
    );
    let fill = inside as f64 / polygon_area(&hull);
    assert!(
        fill > 0.3,
        "{what}: the torso fills {fill:.2} of its outline"
    );
    camera.project(&torso(film, k))
}

#[test]
fn the_gif_has_a_frame_per_interval_and_draws_the_torso_where_it_is() {
    let film = film();
    assert_eq!(film.trace.steps(), 6);
    // One frame every 0.04 s rounded to whole physics steps (3 of the default 12 ms), from
    // the reset to the last tick.
    let dt = physics::WorldConfig::default().dt;
    let every = (0.04 / dt).round();
    assert!((film.frame_interval - every * dt).abs() < 1e-12);
    let last = film.frames.last().unwrap();
    assert_eq!(film.frames.len() as u64, last.tick / every as u64 + 1);
    assert!(film.frame_steps.windows(2).all(|w| w[0] <= w[1]));
    assert_eq!(*film.frame_steps.last().unwrap(), 6);

    let dir = tempfile::tempdir().unwrap();
    for view in [View::Side, View::Top, View::Perspective] {
        let camera = Camera::new(view, &film, (480, 360));
        // The exact frames: no stray torso colour anywhere near the torso.
        let mut moved = 0.0f64;
        for k in (0..film.frames.len()).step_by(3) {
            let image = render_frame(&film, k, &camera, "test").unwrap();
            let at = check_torso(&film, &camera, k, &image, 3, 0.0);
            let start = camera.project(&torso(&film, 0));
            moved = moved.max((at.0 - start.0).hypot(at.1 - start.1));
        }
        // The check has teeth: the torso travels far beyond its own outline.
        assert!(moved > 40.0, "{view:?}: torso moved only {moved:.0} px");

        // The GIF: one frame per film frame at the film's interval, the same pictures.
        let path = dir.path().join(format!("{view:?}.gif"));
        draw_film_gif(&film, &camera, "test", &path).unwrap();
        let mut options = gif::DecodeOptions::new();
        options.set_color_output(gif::ColorOutput::RGBA);
        let mut decoder = options
            .read_info(std::fs::File::open(&path).unwrap())
            .unwrap();
        let mut k = 0;
        while let Some(frame) = decoder.read_next_frame().unwrap() {
            assert_eq!(frame.delay, 4, "{view:?}: 40 ms per frame");
            assert_eq!((frame.width, frame.height), (480, 360));
            check_torso(&film, &camera, k, &frame.buffer, 4, 0.1);
            k += 1;
        }
        assert_eq!(
            k,
            film.frames.len(),
            "{view:?}: one GIF frame per film frame"
        );
    }
}

#[test]
fn the_gltf_scene_keys_the_torso_pose_at_every_frame() {
    let film = film();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("episode.glb");
    viz::gltf::write_glb(&film, &path).unwrap();
    let gltf = gltf::Gltf::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    let blob = gltf.blob.as_ref().unwrap();
    let read = |accessor: &gltf::Accessor| -> Vec<f32> {
        let view = accessor.view().unwrap();
        let start = view.offset() + accessor.offset();
        let n = accessor.count() * accessor.dimensions().multiplicity();
        blob[start..start + 4 * n]
            .chunks(4)
            .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
            .collect()
    };
    let torso_node = gltf.nodes().find(|n| n.name() == Some("torso")).unwrap();
    let footprints = gltf
        .nodes()
        .filter(|n| n.name().is_some_and(|s| s.starts_with("step ")))
        .count();
    assert_eq!(footprints, 2 * film.trace.steps());
    let animation = gltf
        .animations()
        .find(|a| a.name() == Some(viz::gltf::ANIMATION))
        .unwrap();
    let channel = animation
        .channels()
        .find(|c| {
            c.target().node().index() == torso_node.index()
                && c.target().property() == gltf::animation::Property::Translation
        })
        .unwrap();
    let times = read(&channel.sampler().input());
    let positions = read(&channel.sampler().output());
    assert_eq!(times.len(), film.frames.len());
    for (k, frame) in film.frames.iter().enumerate() {
        assert!((f64::from(times[k]) - frame.time).abs() < 1e-5);
        let p = torso(&film, k);
        for d in 0..3 {
            assert!(
                (f64::from(positions[3 * k + d]) - p[d]).abs() < 1e-5,
                "frame {k}"
            );
        }
    }
}
