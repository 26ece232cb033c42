//! RGB-D rendering of the simulated scene, as the paper's Kinect saw it (§6.1): the landmarks as
//! boxes (footprint × height) in their map colours, a floor, walls at the map bounds, people as
//! grey cylinders, Lambert shading by face normal, Kinect-like depth noise and holes.
//!
//! A ray caster with the camera model of [`roc_core::camera::modal_boxes`]: each pixel column
//! is one horizontal ray from the optical centre; each row tilts it by its vertical angle, so
//! a pixel sees the first surface (a box side or top, a cylinder, the floor, a wall) that its
//! 3-D ray meets. Colour images are `rgb8`, depth images `16UC1` millimetres (0 = no return),
//! registered: one pixel grid.

use nalgebra::{Isometry2, Point2, Vector2};
use roc_core::Map;
use roc_core::camera::{Intrinsics, Occluder};

use crate::rng::SimRng;
use crate::sensors::SensorNoise;

/// The colour image topic of simulated logs.
pub const COLOR_TOPIC: &str = "/camera/rgb/image_raw";
/// The registered depth image topic of simulated logs.
pub const DEPTH_TOPIC: &str = "/camera/depth_registered/image_raw";
/// The true visible boxes of the landmarks in each rendered image (`vision_msgs` detections:
/// box of the landmark's pixels, score = visible share of its columns, pose = true centre).
pub const TRUE_BOXES_TOPIC: &str = "/pqs/ground_truth/visible_boxes";

/// How the images are made.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImageOptions {
    /// Image pairs per second (at most the detection rate; every k-th detection frame), Hz.
    pub rate_hz: f64,
    /// Height of the walls at the map bounds, m.
    pub wall_height: f64,
    /// Nearer than this the depth camera sees nothing, m (Kinect v1: about 0.5).
    pub min_depth: f64,
    /// A depth step larger than this share of the depth between neighbouring pixels is an
    /// edge, where the depth camera may give no return.
    pub edge_jump: f64,
    /// Chance that a pixel on a depth edge has no return.
    pub edge_hole_chance: f64,
    /// Whether the camera is RGB-D: false writes colour images only (no depth topic).
    pub depth: bool,
}

impl Default for ImageOptions {
    fn default() -> Self {
        ImageOptions {
            rate_hz: 30.0,
            wall_height: 2.5,
            min_depth: 0.5,
            edge_jump: 0.05,
            edge_hole_chance: 0.5,
            depth: true,
        }
    }
}

/// One rendered RGB-D pair with the true labels.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RenderedFrame {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// `rgb8` bytes, row-major, no padding.
    pub rgb: Vec<u8>,
    /// Depth, mm, row-major (0 = no return).
    pub depth_mm: Vec<u16>,
    /// Per pixel, the landmark seen (map index + 1), 0 for anything else.
    pub labels: Vec<u8>,
}

impl RenderedFrame {
    /// The depth image as little-endian bytes (`16UC1`, `is_bigendian = 0`).
    pub fn depth_bytes(&self) -> Vec<u8> {
        self.depth_mm.iter().flat_map(|v| v.to_le_bytes()).collect()
    }

    /// The true visible box of each of the first `n` landmarks (map order):
    /// `[u_min, v_min, u_max, v_max]` in pixels, right and bottom exclusive, and its pixel
    /// count; `None` for a landmark that shows nowhere.
    pub fn visible_boxes(&self, n: usize) -> Vec<Option<([f64; 4], u64)>> {
        let w = self.width.max(1) as usize;
        let mut acc = vec![([usize::MAX, usize::MAX, 0, 0], 0u64); n];
        for (y, row) in self.labels.chunks_exact(w).enumerate() {
            for (x, &l) in row.iter().enumerate() {
                if let Some((b, count)) = usize::from(l).checked_sub(1).and_then(|i| acc.get_mut(i))
                {
                    *b = [b[0].min(x), b[1].min(y), b[2].max(x + 1), b[3].max(y + 1)];
                    *count += 1;
                }
            }
        }
        acc.into_iter()
            .map(|(b, count)| (count > 0).then(|| (b.map(|v| v as f64), count)))
            .collect()
    }

    /// The true visible box of landmark `i` (see [`RenderedFrame::visible_boxes`]).
    pub fn visible_box(&self, i: usize) -> Option<([f64; 4], u64)> {
        self.visible_boxes(i + 1).pop().flatten()
    }
}

/// A surface met by a column's ray: where it starts and ends along the ray (m), its height,
/// the normal of the face it is entered by, its colour and its label.
#[derive(Debug, Clone, Copy)]
struct Hit {
    t_in: f64,
    t_out: f64,
    height: f64,
    /// The shaded colour of the side the ray enters and of the top (shaded once per column,
    /// not per pixel).
    side: [u8; 3],
    top: [u8; 3],
    label: u8,
}

impl Hit {
    fn new(
        t_in: f64,
        t_out: f64,
        height: f64,
        normal: Vector2<f64>,
        albedo: [f64; 3],
        label: u8,
    ) -> Self {
        Hit {
            t_in,
            t_out,
            height,
            side: shade(albedo, [normal.x, normal.y, 0.0]),
            top: shade(albedo, [0.0, 0.0, 1.0]),
            label,
        }
    }
}

/// Light direction (world x, y, up), normalised in [`shade`].
const LIGHT: [f64; 3] = [0.4, 0.6, 0.7];
const AMBIENT: f64 = 0.45;
const FLOOR: [f64; 3] = [140.0, 132.0, 120.0];
const WALL: [f64; 3] = [200.0, 198.0, 190.0];
const PERSON: [f64; 3] = [82.0, 78.0, 92.0];
const CEILING: [u8; 3] = [215, 215, 215];
const GREY: [u8; 3] = [128, 128, 128];

fn shade(albedo: [f64; 3], n: [f64; 3]) -> [u8; 3] {
    let norm = (LIGHT[0] * LIGHT[0] + LIGHT[1] * LIGHT[1] + LIGHT[2] * LIGHT[2]).sqrt();
    let lambert = ((n[0] * LIGHT[0] + n[1] * LIGHT[1] + n[2] * LIGHT[2]) / norm).max(0.0);
    let f = AMBIENT + (1.0 - AMBIENT) * lambert;
    albedo.map(|c| (c * f).round().clamp(0.0, 255.0) as u8)
}

/// Entry and exit of the ray `origin + t·dir` through a convex footprint, with the outward
/// normal of the entry edge; the entry distance is [`roc_core::Footprint::ray_distance`]'s.
fn footprint_hit(
    fp: &roc_core::Footprint,
    origin: Point2<f64>,
    dir: Vector2<f64>,
) -> Option<(f64, f64, Vector2<f64>)> {
    let t_in = fp.ray_distance(origin, dir)?;
    // The exit is the entry of the reversed ray from beyond the footprint.
    let c = fp.centroid();
    let radius = fp
        .vertices()
        .iter()
        .map(|v| (v - c).norm())
        .fold(0.0, f64::max);
    let reach = t_in + 2.0 * radius + 1.0;
    let far = origin + reach * dir;
    let t_out = reach - fp.ray_distance(far, -dir).unwrap_or(reach - t_in);
    let p = origin + t_in * dir;
    let normal = fp
        .edges()
        .map(|(a, b)| {
            let e = (b - a).normalize();
            // Counter-clockwise edges: the outward normal is the edge turned clockwise.
            let n = Vector2::new(e.y, -e.x);
            ((p - a).dot(&n).abs(), n)
        })
        .min_by(|x, y| x.0.total_cmp(&y.0))
        .map_or(-dir, |(_, n)| n);
    Some((t_in, t_out.max(t_in), normal))
}

fn circle_hit(
    origin: Point2<f64>,
    dir: Vector2<f64>,
    c: Point2<f64>,
    r: f64,
) -> Option<(f64, f64, Vector2<f64>)> {
    let oc = origin - c;
    let b = oc.dot(&dir);
    let disc = b * b - (oc.norm_squared() - r * r);
    if disc < 0.0 {
        return None;
    }
    let (t0, t1) = (-b - disc.sqrt(), -b + disc.sqrt());
    if t0 < 0.0 {
        return None;
    }
    let n = (origin + t0 * dir - c) / r;
    Some((t0, t1, n))
}

/// Where the ray leaves the map bounds (m along it) and the wall's normal facing the camera;
/// `None` when the camera is outside them.
fn wall_hit(map: &Map, origin: Point2<f64>, dir: Vector2<f64>) -> Option<(f64, Vector2<f64>)> {
    let b = map.bounds;
    if !b.contains(origin) {
        return None;
    }
    let mut best = (f64::INFINITY, Vector2::zeros());
    if dir.x > 1e-12 {
        best = best.min_by_t((b.max.x - origin.x) / dir.x, Vector2::new(-1.0, 0.0));
    } else if dir.x < -1e-12 {
        best = best.min_by_t((b.min.x - origin.x) / dir.x, Vector2::new(1.0, 0.0));
    }
    if dir.y > 1e-12 {
        best = best.min_by_t((b.max.y - origin.y) / dir.y, Vector2::new(0.0, -1.0));
    } else if dir.y < -1e-12 {
        best = best.min_by_t((b.min.y - origin.y) / dir.y, Vector2::new(0.0, 1.0));
    }
    best.0.is_finite().then_some(best)
}

trait MinByT {
    fn min_by_t(self, t: f64, n: Vector2<f64>) -> Self;
}

impl MinByT for (f64, Vector2<f64>) {
    fn min_by_t(self, t: f64, n: Vector2<f64>) -> Self {
        if t < self.0 { (t, n) } else { self }
    }
}

/// The renderer: options, the depth noise model and a reused buffer.
#[derive(Debug, Clone)]
pub struct Renderer {
    /// Image options.
    pub options: ImageOptions,
    /// Depth σ = `noise.depth_k`·z², no return beyond `noise.max_depth`.
    pub noise: SensorNoise,
    /// Clean optical depth per pixel, m (0 = nothing), for the noise and edge passes.
    z_clean: Vec<f64>,
}

impl Renderer {
    /// A renderer with `options` and the sensors' `noise`.
    pub fn new(options: ImageOptions, noise: SensorNoise) -> Renderer {
        Renderer {
            options,
            noise,
            z_clean: Vec::new(),
        }
    }

    /// Renders the view from `world_from_camera` (floor plane, x along the optical axis) into
    /// `out`: the map's landmarks, walls at its bounds, `occluders` as people; depth noise,
    /// no return out of range and, by chance, on depth edges. Draws from `rng` only.
    pub fn render(
        &mut self,
        map: &Map,
        k: &Intrinsics,
        world_from_camera: &Isometry2<f64>,
        occluders: &[Occluder],
        rng: &mut SimRng,
        out: &mut RenderedFrame,
    ) {
        let (options, noise) = (&self.options, &self.noise);
        let z_clean = &mut self.z_clean;
        let (w, h) = (k.width as usize, k.height as usize);
        out.width = k.width;
        out.height = k.height;
        out.rgb.clear();
        out.rgb.resize(3 * w * h, 0);
        out.depth_mm.clear();
        out.depth_mm.resize(w * h, 0);
        out.labels.clear();
        out.labels.resize(w * h, 0);
        let mount = map.camera.mount_height;
        let origin = Point2::from(world_from_camera.translation.vector);
        z_clean.clear();
        z_clean.resize(w * h, 0.0);
        let mut hits: Vec<Hit> = Vec::with_capacity(map.landmarks().len() + occluders.len());
        let floor_rgb = shade(FLOOR, [0.0, 0.0, 1.0]);
        for col in 0..w {
            let angle = k.column_angle(col as f64 + 0.5);
            let dir = world_from_camera.rotation * Vector2::new(angle.cos(), angle.sin());
            let axial = angle.cos();
            hits.clear();
            for (i, l) in map.landmarks().iter().enumerate() {
                if let Some((t_in, t_out, normal)) = footprint_hit(&l.footprint, origin, dir) {
                    hits.push(Hit::new(
                        t_in,
                        t_out,
                        l.height,
                        normal,
                        l.color.unwrap_or(GREY).map(f64::from),
                        u8::try_from(i + 1).unwrap_or(0),
                    ));
                }
            }
            for o in occluders {
                if let Some((t_in, t_out, normal)) = circle_hit(origin, dir, o.center, o.radius) {
                    hits.push(Hit::new(t_in, t_out, o.height, normal, PERSON, 0));
                }
            }
            hits.sort_by(|a, b| a.t_in.total_cmp(&b.t_in));
            let wall = wall_hit(map, origin, dir);
            let wall_rgb = wall.map(|(_, n)| shade(WALL, [n.x, n.y, 0.0]));
            for row in 0..h {
                // Height of the ray above the floor at distance t along `dir`: mount − s·t.
                let s = (row as f64 + 0.5 - k.cy) / k.fy * axial;
                let t_floor = if s > 0.0 { mount / s } else { f64::INFINITY };
                let mut seen: Option<(f64, [u8; 3], u8)> = None;
                for hit in &hits {
                    if t_floor <= hit.t_in {
                        break;
                    }
                    let h_in = mount - s * hit.t_in;
                    if (0.0..=hit.height).contains(&h_in) {
                        seen = Some((hit.t_in, hit.side, hit.label));
                        break;
                    }
                    if h_in > hit.height && s > 0.0 {
                        let t_top = (mount - hit.height) / s;
                        if t_top <= hit.t_out {
                            seen = Some((t_top, hit.top, hit.label));
                            break;
                        }
                    }
                }
                let (t, rgb, label) = seen.unwrap_or_else(|| match (wall, wall_rgb) {
                    (Some((t_wall, _)), _) if t_floor < t_wall => (t_floor, floor_rgb, 0),
                    (Some((t_wall, _)), Some(rgb)) if mount - s * t_wall <= options.wall_height => {
                        (t_wall, rgb, 0)
                    }
                    (Some(_), _) => (f64::INFINITY, CEILING, 0),
                    (None, _) if t_floor.is_finite() => (t_floor, floor_rgb, 0),
                    (None, _) => (f64::INFINITY, CEILING, 0),
                });
                let i = row * w + col;
                out.rgb[3 * i..3 * i + 3].copy_from_slice(&rgb);
                out.labels[i] = label;
                z_clean[i] = if t.is_finite() { t * axial } else { 0.0 };
            }
        }
        // Depth: noise along the ray, no return out of range and, by chance, on depth edges.
        for row in 0..h {
            for col in 0..w {
                let i = row * w + col;
                let z = z_clean[i];
                if z < options.min_depth || z > noise.max_depth {
                    continue;
                }
                let jump = |j: usize| (z_clean[j] - z).abs() > options.edge_jump * z;
                let edge = (col + 1 < w && jump(i + 1))
                    || (row + 1 < h && jump(i + w))
                    || (col > 0 && jump(i - 1))
                    || (row > 0 && jump(i - w));
                if edge && rng.chance(options.edge_hole_chance) {
                    continue;
                }
                let noisy = z + noise.depth_k * z * z * rng.normal();
                out.depth_mm[i] = (noisy * 1000.0).round().clamp(1.0, 65535.0) as u16;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use roc_core::camera::{modal_boxes, world_from_camera};

    fn map() -> Map {
        Map::from_toml(roc_core::THREE_BOXES_TOML).expect("embedded map")
    }

    fn render_at(pose: Isometry2<f64>, occluders: &[Occluder], seed: u64) -> RenderedFrame {
        let m = map();
        let k = Intrinsics::from_camera(&m.camera);
        let mut out = RenderedFrame::default();
        Renderer::new(ImageOptions::default(), SensorNoise::default()).render(
            &m,
            &k,
            &pose,
            occluders,
            &mut SimRng::new(seed),
            &mut out,
        );
        out
    }

    #[test]
    fn a_box_ahead_matches_its_modal_box() {
        let m = map();
        // 3 m south of the red box, looking north.
        let pose = Isometry2::new(Vector2::new(0.0, -3.0), std::f64::consts::FRAC_PI_2);
        let f = render_at(pose, &[], 1);
        let (b, _) = f.visible_box(0).expect("red visible");
        let modal = modal_boxes(&m, &pose, &[]);
        let red = modal.iter().find(|b| b.landmark == 0).expect("red");
        for (got, want) in b.iter().zip([red.u_min, red.v_min, red.u_max, red.v_max]) {
            assert!((got - want).abs() <= 1.5, "{b:?} vs {red:?}");
        }
        // Colour: the red face is red, the floor below is grey, depth is about 2.8 m.
        let (u, v) = (320usize, ((b[1] + b[3]) / 2.0) as usize);
        let px = &f.rgb[3 * (v * 640 + u)..3 * (v * 640 + u) + 3];
        assert!(px[0] > 2 * px[1] && px[0] > 2 * px[2], "{px:?}");
        let z = f64::from(f.depth_mm[v * 640 + u]) / 1000.0;
        assert!((z - 2.8).abs() < 0.1, "{z}");
        let floor = &f.rgb[3 * (470 * 640 + 320)..3 * (470 * 640 + 320) + 3];
        assert!(floor[0].abs_diff(floor[2]) < 40, "{floor:?}");
    }

    #[test]
    fn people_hide_and_rendering_is_deterministic() {
        let pose = Isometry2::new(Vector2::new(0.0, -3.0), std::f64::consts::FRAC_PI_2);
        let person = Occluder {
            center: Point2::new(0.0, -2.0),
            radius: 0.3,
            height: 1.7,
        };
        let f = render_at(pose, &[person], 7);
        assert!(f.visible_box(0).is_none());
        assert_eq!(f, render_at(pose, &[person], 7));
        assert_ne!(f.depth_mm, render_at(pose, &[person], 8).depth_mm);
    }

    #[test]
    fn the_robots_view_on_the_loop_shows_boxes() {
        let m = map();
        let robot = Isometry2::new(Vector2::new(1.5, -2.5), 0.0);
        let cam = world_from_camera(&robot, &m.camera);
        let f = render_at(cam, &[], 3);
        let seen = (0..3).filter(|&i| f.visible_box(i).is_some()).count();
        assert!(seen >= 2, "{seen}");
        // Some depth pixels are holes (edges; the far wall is beyond range), the boxes are not.
        let holes = f.depth_mm.iter().filter(|&&d| d == 0).count();
        assert!(holes > 0, "{holes}");
        let on_boxes = f.labels.iter().filter(|&&l| l != 0).count();
        let box_holes = f
            .labels
            .iter()
            .zip(&f.depth_mm)
            .filter(|(l, d)| **l != 0 && **d == 0)
            .count();
        assert!(box_holes * 10 < on_boxes, "{box_holes} of {on_boxes}");
        if let Ok(dir) = std::env::var("PQS_RENDER_DUMP") {
            let mut ppm = format!("P6 {} {} 255\n", f.width, f.height).into_bytes();
            ppm.extend_from_slice(&f.rgb);
            std::fs::write(format!("{dir}/render.ppm"), ppm).expect("dump");
            let mut pgm = format!("P5 {} {} 255\n", f.width, f.height).into_bytes();
            pgm.extend(f.depth_mm.iter().map(|&d| (d / 32).min(255) as u8));
            std::fs::write(format!("{dir}/depth.pgm"), pgm).expect("dump");
        }
    }
}
