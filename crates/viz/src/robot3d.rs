//! A filmed footstep3d episode ([`env::evaluation::film::Film`]) drawn in 3D: the simulated
//! robot's link boxes as shaded solids from a camera, with the ground grid, the footprints
//! the feet have left, the goal, obstacles (translucent) and the ball, and the time, step and
//! outcome printed on each frame. A GIF has one frame per film frame, played at the film's
//! own pace; a PNG is one frame.
//!
//! Faces are drawn far to near by their centres (the painter's algorithm) with back faces
//! culled: right for the robot's separate boxes; where two boxes touch or overlap (a joint),
//! a face may now and then cover a slightly nearer one.

use crate::{FONT, PlotError, Result, finish, partial_path, plot_error, register_font};
use env::evaluation::film::Film;
use env::footstep::scenario::BALL_RADIUS;
use env::footstep3d::OBSTACLE_HEIGHT;
use nalgebra::{Isometry3, Point3, Vector3};
use physics::LinkBox;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use walk::Pose2;

/// The torso's colour, unique in the picture (tests find the torso by it).
pub const TORSO: RGBColor = RGBColor(230, 120, 20);
const LINK: RGBColor = RGBColor(90, 120, 170);
const FOOT: RGBColor = RGBColor(60, 70, 90);
const OBSTACLE: RGBColor = RGBColor(120, 120, 120);
const BALL: RGBColor = RGBColor(250, 250, 250);
const GRID: RGBColor = RGBColor(215, 215, 215);
const LEFT: RGBColor = RGBColor(31, 119, 180);
const RIGHT: RGBColor = RGBColor(214, 39, 40);
const GOAL: RGBColor = RGBColor(44, 160, 44);
/// The sole's length and width [m], for footprints.
const SOLE: (f64, f64) = (0.18, 0.106);
/// Pixels kept free around the scene, and above it for the text.
const MARGIN: f64 = 16.0;
const TEXT_BAND: f64 = 44.0;

/// Where the camera looks from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum View {
    /// From the side (−y), orthographic: forward is right, up is up.
    Side,
    /// From behind and above on the left, with perspective.
    Perspective,
    /// From above, orthographic: x right, y up (the top views' orientation).
    Top,
}

/// An image size written `640x480`, each side 64 to 4096 pixels, as (640, 480).
pub fn parse_size(text: &str) -> std::result::Result<(u32, u32), String> {
    let parse = |v: &str| {
        v.trim()
            .parse::<u32>()
            .ok()
            .filter(|n| (64..=4096).contains(n))
    };
    match text.split_once(['x', 'X']) {
        Some((w, h)) => match (parse(w), parse(h)) {
            (Some(w), Some(h)) => Ok((w, h)),
            _ => Err(format!(
                "{text}: width and height must be whole numbers from 64 to 4096"
            )),
        },
        None => Err(format!("{text}: expected WIDTHxHEIGHT, e.g. 640x480")),
    }
}

/// A camera fitted to a film: projects world points to pixels of a `size` image.
#[derive(Clone, Debug)]
pub struct Camera {
    /// World to camera frame (the camera looks along its −z, y up).
    view: Isometry3<f64>,
    perspective: bool,
    scale: f64,
    offset: (f64, f64),
    /// The ground grid's extent: x from, x to, y from, y to [m].
    grid: (f64, f64, f64, f64),
    /// Image size in pixels.
    pub size: (u32, u32),
}

impl Camera {
    /// A camera looking from `view` that fits everything the film shows into the image.
    pub fn new(view: View, film: &Film, size: (u32, u32)) -> Camera {
        let points = scene_points(film);
        let (lo, hi) = points.iter().fold(
            (Vector3::repeat(f64::MAX), Vector3::repeat(f64::MIN)),
            |(lo, hi), p| (lo.inf(&p.coords), hi.sup(&p.coords)),
        );
        let centre = Point3::from((lo + hi) / 2.0);
        let reach = ((hi - lo).norm() / 2.0).max(0.5);
        let (eye, up, perspective) = match view {
            View::Side => (centre - Vector3::y() * 4.0 * reach, Vector3::z(), false),
            View::Top => (centre + Vector3::z() * 4.0 * reach, Vector3::y(), false),
            View::Perspective => {
                let direction = Vector3::new(-0.55, -0.75, 0.55).normalize();
                (centre + direction * 2.2 * reach, Vector3::z(), true)
            }
        };
        // Whole half metres around everything, half a metre more on each side.
        let snap = |v: f64| (v * 2.0).floor() / 2.0;
        let grid = (
            snap(lo.x) - 0.5,
            snap(hi.x) + 1.0,
            snap(lo.y) - 0.5,
            snap(hi.y) + 1.0,
        );
        let mut camera = Camera {
            view: Isometry3::look_at_rh(&eye, &centre, &up),
            perspective,
            scale: 1.0,
            offset: (0.0, 0.0),
            grid,
            size,
        };
        let raw: Vec<(f64, f64)> = points.iter().map(|p| camera.image_plane(p)).collect();
        let (x0, x1, y0, y1) = raw.iter().fold(
            (f64::MAX, f64::MIN, f64::MAX, f64::MIN),
            |(x0, x1, y0, y1), &(x, y)| (x0.min(x), x1.max(x), y0.min(y), y1.max(y)),
        );
        let (w, h) = (f64::from(size.0), f64::from(size.1));
        let room = (w - 2.0 * MARGIN, h - 2.0 * MARGIN - TEXT_BAND);
        camera.scale = (room.0 / (x1 - x0).max(1e-6)).min(room.1 / (y1 - y0).max(1e-6));
        let used = ((x1 - x0) * camera.scale, (y1 - y0) * camera.scale);
        camera.offset = (
            (w - used.0) / 2.0 - x0 * camera.scale,
            TEXT_BAND + MARGIN + (room.1 - used.1) / 2.0 + y1 * camera.scale,
        );
        camera
    }

    /// A point on the image plane, before scaling to pixels.
    fn image_plane(&self, p: &Point3<f64>) -> (f64, f64) {
        let q = self.view * p;
        if self.perspective {
            let depth = (-q.z).max(1e-3);
            (q.x / depth, q.y / depth)
        } else {
            (q.x, q.y)
        }
    }

    /// The pixel (x right, y down) where `p` appears.
    pub fn project(&self, p: &Point3<f64>) -> (f64, f64) {
        let (x, y) = self.image_plane(p);
        (
            self.offset.0 + self.scale * x,
            self.offset.1 - self.scale * y,
        )
    }

    /// How far in front of the camera `p` is.
    fn depth(&self, p: &Point3<f64>) -> f64 {
        -(self.view * p).z
    }

    /// Whether a face at `centre` with outward `normal` faces the camera.
    fn sees(&self, centre: &Point3<f64>, normal: &Vector3<f64>) -> bool {
        let towards = if self.perspective {
            self.view.inverse() * Point3::origin() - centre
        } else {
            self.view.inverse_transform_vector(&Vector3::z())
        };
        normal.dot(&towards) > 0.0
    }

    /// The on-screen radius of a sphere of `radius` at `centre`.
    fn radius(&self, centre: &Point3<f64>, radius: f64) -> f64 {
        if self.perspective {
            self.scale * radius / self.depth(centre).max(1e-3)
        } else {
            self.scale * radius
        }
    }
}

/// Every point the film shows: the robot's box corners in every frame, the start, the goal,
/// the obstacles and the ball.
fn scene_points(film: &Film) -> Vec<Point3<f64>> {
    let mut points: Vec<Point3<f64>> = film
        .frames
        .iter()
        .flat_map(|f| f.boxes.iter().flat_map(corners))
        .filter(|p| p.coords.iter().all(|v| v.is_finite()))
        .collect();
    let goal = film.scenario.goal;
    points.push(Point3::new(goal.x, goal.y, 0.0));
    for o in &film.scenario.obstacles {
        for z in [0.0, OBSTACLE_HEIGHT] {
            points.push(Point3::new(o.x - o.radius, o.y - o.radius, z));
            points.push(Point3::new(o.x + o.radius, o.y + o.radius, z));
        }
    }
    if let Some(ball) = film.scenario.ball {
        points.push(Point3::new(ball.x, ball.y, 2.0 * BALL_RADIUS));
    }
    points
}

/// The 8 corners of a box.
fn corners(b: &LinkBox) -> [Point3<f64>; 8] {
    let h = b.half_extents;
    std::array::from_fn(|i| {
        let sign = |bit: usize| if i & bit == 0 { -1.0 } else { 1.0 };
        b.pose * Point3::new(sign(1) * h.x, sign(2) * h.y, sign(4) * h.z)
    })
}

/// Something drawn in the painter's order.
enum Shape {
    /// A filled convex polygon with an outline.
    Polygon(Vec<(i32, i32)>, RGBAColor),
    /// A filled disc (the ball).
    Disc((i32, i32), i32, RGBAColor),
}

/// `colour` lit by a light from above-left-behind: brighter where `normal` faces it.
fn shade(colour: RGBColor, normal: &Vector3<f64>, alpha: f64) -> RGBAColor {
    let light = Vector3::new(-0.3, -0.5, 1.0).normalize();
    let k = 0.55 + 0.45 * normal.dot(&light).max(0.0);
    let c = |v: u8| (f64::from(v) * k).round() as u8;
    RGBAColor(c(colour.0), c(colour.1), c(colour.2), alpha)
}

/// The visible faces of a convex solid given as faces of corner points with outward normals.
fn faces(
    camera: &Camera,
    faces: impl IntoIterator<Item = (Vec<Point3<f64>>, Vector3<f64>)>,
    colour: RGBColor,
    alpha: f64,
    out: &mut Vec<(f64, Shape)>,
) {
    for (points, normal) in faces {
        let centre = Point3::from(points.iter().map(|p| p.coords).sum::<Vector3<f64>>())
            / points.len() as f64;
        if !camera.sees(&centre, &normal) {
            continue;
        }
        let pixels = points.iter().map(|p| pixel(camera, p)).collect();
        out.push((
            camera.depth(&centre),
            Shape::Polygon(pixels, shade(colour, &normal, alpha)),
        ));
    }
}

fn pixel(camera: &Camera, p: &Point3<f64>) -> (i32, i32) {
    let (x, y) = camera.project(p);
    (x.round() as i32, y.round() as i32)
}

/// The six faces of a box with their outward normals.
fn box_faces(b: &LinkBox) -> Vec<(Vec<Point3<f64>>, Vector3<f64>)> {
    let c = corners(b);
    // Corner index bits: 1 = +x, 2 = +y, 4 = +z; each face lists its corners in a cycle.
    let quads: [([usize; 4], Vector3<f64>); 6] = [
        ([0, 2, 6, 4], -Vector3::x()),
        ([1, 3, 7, 5], Vector3::x()),
        ([0, 1, 5, 4], -Vector3::y()),
        ([2, 3, 7, 6], Vector3::y()),
        ([0, 1, 3, 2], -Vector3::z()),
        ([4, 5, 7, 6], Vector3::z()),
    ];
    quads
        .iter()
        .map(|(idx, n)| (idx.iter().map(|&i| c[i]).collect(), b.pose.rotation * n))
        .collect()
}

/// The side and top faces of an upright cylinder as a 16-sided prism.
fn cylinder_faces(x: f64, y: f64, r: f64, height: f64) -> Vec<(Vec<Point3<f64>>, Vector3<f64>)> {
    const SIDES: usize = 16;
    let at = |k: usize, z: f64| {
        let a = std::f64::consts::TAU * k as f64 / SIDES as f64;
        Point3::new(x + r * a.cos(), y + r * a.sin(), z)
    };
    let mut out: Vec<_> = (0..SIDES)
        .map(|k| {
            let a = std::f64::consts::TAU * (k as f64 + 0.5) / SIDES as f64;
            let quad = vec![at(k, 0.0), at(k + 1, 0.0), at(k + 1, height), at(k, height)];
            (quad, Vector3::new(a.cos(), a.sin(), 0.0))
        })
        .collect();
    out.push(((0..SIDES).map(|k| at(k, height)).collect(), Vector3::z()));
    out
}

/// A flat rectangle on the ground: a footprint.
fn ground_rectangle(pose: &Pose2, (length, width): (f64, f64)) -> Vec<Point3<f64>> {
    let (s, c) = pose.theta.sin_cos();
    [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)]
        .iter()
        .map(|(a, b)| {
            let (dx, dy) = (a * length / 2.0, b * width / 2.0);
            Point3::new(pose.x + c * dx - s * dy, pose.y + s * dx + c * dy, 0.001)
        })
        .collect()
}

type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

/// Draws frame `index` of `film` with `camera`, `title` on top.
fn draw_frame(
    area: &Area<'_>,
    film: &Film,
    index: usize,
    camera: &Camera,
    title: &str,
) -> Result<()> {
    area.fill(&WHITE).map_err(plot_error)?;
    draw_ground(area, film, index, camera)?;
    let frame = &film.frames[index];
    let mut shapes: Vec<(f64, Shape)> = Vec::new();
    for b in &frame.boxes {
        if !b.pose.translation.vector.iter().all(|v| v.is_finite()) {
            continue;
        }
        let colour = match b.link.as_str() {
            "torso" => TORSO,
            l if l.ends_with("foot") => FOOT,
            _ => LINK,
        };
        faces(camera, box_faces(b), colour, 1.0, &mut shapes);
    }
    for o in &film.scenario.obstacles {
        let prism = cylinder_faces(o.x, o.y, o.radius, OBSTACLE_HEIGHT);
        faces(camera, prism, OBSTACLE, 0.35, &mut shapes);
    }
    if let Some(ball) = frame.ball.filter(|b| b.iter().all(|v| v.is_finite())) {
        let centre = Point3::from(ball);
        let r = camera.radius(&centre, BALL_RADIUS).round() as i32;
        let disc = Shape::Disc(pixel(camera, &centre), r.max(1), BALL.to_rgba());
        shapes.push((camera.depth(&centre), disc));
    }
    shapes.sort_by(|a, b| b.0.total_cmp(&a.0));
    for (_, shape) in shapes {
        match shape {
            Shape::Polygon(points, colour) => {
                let outline: Vec<(i32, i32)> = points.iter().copied().chain([points[0]]).collect();
                area.draw(&Polygon::new(points, colour.filled()))
                    .map_err(plot_error)?;
                let edge = RGBAColor(40, 40, 40, colour.3.max(0.5));
                area.draw(&PathElement::new(outline, edge))
                    .map_err(plot_error)?;
            }
            Shape::Disc(centre, r, colour) => {
                area.draw(&Circle::new(centre, r, colour.filled()))
                    .map_err(plot_error)?;
                area.draw(&Circle::new(centre, r, BLACK))
                    .map_err(plot_error)?;
            }
        }
    }
    draw_text(area, film, index, title)
}

/// The ground grid (0.5 m), the footprints left up to this frame's step, and the goal.
fn draw_ground(area: &Area<'_>, film: &Film, index: usize, camera: &Camera) -> Result<()> {
    let line = |a: Point3<f64>, b: Point3<f64>| {
        PathElement::new(vec![pixel(camera, &a), pixel(camera, &b)], GRID)
    };
    let (gx0, gx1, gy0, gy1) = camera.grid;
    let mut x = gx0;
    while x <= gx1 + 1e-9 {
        area.draw(&line(Point3::new(x, gy0, 0.0), Point3::new(x, gy1, 0.0)))
            .map_err(plot_error)?;
        x += 0.5;
    }
    let mut y = gy0;
    while y <= gy1 + 1e-9 {
        area.draw(&line(Point3::new(gx0, y, 0.0), Point3::new(gx1, y, 0.0)))
            .map_err(plot_error)?;
        y += 0.5;
    }
    let steps_done = (film.frame_steps[index] as usize).saturating_sub(1);
    for feet in film.trace.feet.iter().skip(1).take(steps_done) {
        for (pose, colour) in [(&feet.left, LEFT), (&feet.right, RIGHT)] {
            let pixels = ground_rectangle(pose, SOLE)
                .iter()
                .map(|p| pixel(camera, p))
                .collect::<Vec<_>>();
            area.draw(&Polygon::new(pixels.clone(), colour.mix(0.25).filled()))
                .map_err(plot_error)?;
            let outline: Vec<_> = pixels.iter().copied().chain([pixels[0]]).collect();
            area.draw(&PathElement::new(outline, colour))
                .map_err(plot_error)?;
        }
    }
    let goal = film.scenario.goal;
    let tip = Point3::new(
        goal.x + 0.25 * goal.theta.cos(),
        goal.y + 0.25 * goal.theta.sin(),
        0.0,
    );
    let base = Point3::new(goal.x, goal.y, 0.0);
    let arrow = vec![pixel(camera, &base), pixel(camera, &tip)];
    area.draw(&PathElement::new(arrow, GOAL.stroke_width(3)))
        .map_err(plot_error)?;
    area.draw(&Circle::new(pixel(camera, &base), 4, GOAL.filled()))
        .map_err(plot_error)
}

/// Title, time and step; the outcome from the last step's frames on.
fn draw_text(area: &Area<'_>, film: &Film, index: usize, title: &str) -> Result<()> {
    let frame = &film.frames[index];
    let step = film.frame_steps[index];
    let steps = film.trace.steps();
    let mut status = format!("t = {:.2} s   step {step} of {steps}", frame.time);
    if step as usize >= steps {
        status += &format!("   {}", film.trace.outcome.name());
    }
    let font = (FONT, 15).into_font();
    area.draw(&Text::new(title.to_string(), (8, 6), font.clone()))
        .map_err(plot_error)?;
    area.draw(&Text::new(status, (8, 24), font))
        .map_err(plot_error)
}

/// Writes the whole film as an animated GIF at `out` (atomically), one frame per film frame,
/// each shown for the film's frame interval (GIF counts in hundredths of a second).
pub fn draw_film_gif(film: &Film, camera: &Camera, title: &str, out: &Path) -> Result<()> {
    check_film(film)?;
    register_font();
    let tmp = partial_path(out, "gif")?;
    let delay_ms = (film.frame_interval * 1000.0).round() as u32;
    {
        let area = BitMapBackend::gif(&tmp, camera.size, delay_ms)
            .map_err(|e| write_error(out, e))?
            .into_drawing_area();
        for index in 0..film.frames.len() {
            draw_frame(&area, film, index, camera, title)?;
            area.present().map_err(|e| write_error(out, e))?;
        }
    }
    finish(&tmp, out)
}

/// Frame `index` of the film as RGB pixels, row by row (`camera.size`), exactly as the files
/// show it before a GIF's palette reduces its colours.
pub fn render_frame(film: &Film, index: usize, camera: &Camera, title: &str) -> Result<Vec<u8>> {
    check_frame(film, index)?;
    register_font();
    let (w, h) = camera.size;
    let mut pixels = vec![0; 3 * w as usize * h as usize];
    {
        let area = BitMapBackend::with_buffer(&mut pixels, camera.size).into_drawing_area();
        draw_frame(&area, film, index, camera, title)?;
        area.present().map_err(plot_error)?;
    }
    Ok(pixels)
}

/// Writes frame `index` of the film as a PNG at `out` (atomically).
pub fn draw_film_frame(
    film: &Film,
    index: usize,
    camera: &Camera,
    title: &str,
    out: &Path,
) -> Result<()> {
    check_frame(film, index)?;
    crate::save_png(out, camera.size, |area| {
        draw_frame(area, film, index, camera, title)
    })
}

fn check_frame(film: &Film, index: usize) -> Result<()> {
    check_film(film)?;
    if index >= film.frames.len() {
        return Err(PlotError::Input(format!(
            "frame {index}: the film has {} frames (0 to {})",
            film.frames.len(),
            film.frames.len() - 1
        )));
    }
    Ok(())
}

fn check_film(film: &Film) -> Result<()> {
    if film.frames.is_empty() || film.frames.len() != film.frame_steps.len() {
        return Err(PlotError::Input("the film has no frames".into()));
    }
    Ok(())
}

fn write_error(out: &Path, e: impl std::fmt::Display) -> PlotError {
    PlotError::Write {
        path: out.to_path_buf(),
        message: e.to_string(),
    }
}
