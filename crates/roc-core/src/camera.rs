//! The pinhole camera on the robot: intrinsics, poses and the modal boxes of landmarks in an
//! image (used by the simulator to make detections, and by tests of perception).
//!
//! Landmarks are upright prisms (footprint × height) on the floor. A pixel column sees, from
//! near to far, every footprint its ray crosses; a farther landmark shows in that column only
//! above the nearer ones' tops. The modal box of a landmark is the bounding box of the pixels
//! where it is visible, as a real detector reports it.

use nalgebra::{Isometry2, Point2, Vector2};

use crate::map::{Camera, Map};

/// Pinhole intrinsics in pixels (ROS `K`: fx, fy, cx, cy) and the image size.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Intrinsics {
    /// Focal length along x, pixels.
    pub fx: f64,
    /// Focal length along y, pixels.
    pub fy: f64,
    /// Principal point x, pixels.
    pub cx: f64,
    /// Principal point y, pixels.
    pub cy: f64,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
}

impl Intrinsics {
    /// Intrinsics of an ideal camera with the map's fields of view, centred principal point.
    pub fn from_camera(c: &Camera) -> Intrinsics {
        let (w, h) = (c.width as f64, c.height as f64);
        Intrinsics {
            fx: 0.5 * w / (0.5 * c.hfov).tan(),
            fy: 0.5 * h / (0.5 * c.vfov).tan(),
            cx: 0.5 * w,
            cy: 0.5 * h,
            width: c.width,
            height: c.height,
        }
    }

    /// The horizontal angle of pixel column `u` (radians, positive to the left of the optical
    /// axis, i.e. counter-clockwise seen from above).
    pub fn column_angle(&self, u: f64) -> f64 {
        ((self.cx - u) / self.fx).atan()
    }

    /// The pixel column of a horizontal angle (inverse of [`Intrinsics::column_angle`]).
    pub fn angle_column(&self, angle: f64) -> f64 {
        self.cx - self.fx * angle.tan()
    }
}

/// The camera's pose on the floor plane: `world_from_camera`, x along the optical axis.
pub fn world_from_camera(world_from_robot: &Isometry2<f64>, camera: &Camera) -> Isometry2<f64> {
    world_from_robot * Isometry2::rotation(camera.yaw)
}

/// An extra occluder that is not a landmark (a person walking by): a vertical cylinder.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Occluder {
    /// Centre on the floor, world frame, m.
    pub center: Point2<f64>,
    /// Radius, m.
    pub radius: f64,
    /// Height, m.
    pub height: f64,
}

/// The visible part of one landmark in an image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModalBox {
    /// Landmark index in map order.
    pub landmark: usize,
    /// Left edge, pixels (inclusive column).
    pub u_min: f64,
    /// Right edge, pixels (exclusive).
    pub u_max: f64,
    /// Top edge, pixels.
    pub v_min: f64,
    /// Bottom edge, pixels.
    pub v_max: f64,
    /// The landmark centroid in the optical frame (x right, y down, z forward), m.
    pub center_optical: [f64; 3],
    /// Visible pixel columns over the columns the whole landmark would cover if nothing hid
    /// it (1 = unoccluded).
    pub visible_fraction: f64,
}

/// The modal boxes of the landmarks visible from `world_from_camera`, in map order, with
/// `occluders` hiding what is behind them. Landmarks entirely out of view or hidden give none.
pub fn modal_boxes(
    map: &Map,
    world_from_camera: &Isometry2<f64>,
    occluders: &[Occluder],
) -> Vec<ModalBox> {
    let k = Intrinsics::from_camera(&map.camera);
    let mount = map.camera.mount_height;
    let origin = Point2::from(world_from_camera.translation.vector);
    let n = map.landmarks().len();
    #[derive(Clone, Copy)]
    struct Acc {
        u_min: f64,
        u_max: f64,
        v_min: f64,
        v_max: f64,
        visible: usize,
        covered: usize,
    }
    let mut acc = vec![
        Acc {
            u_min: f64::INFINITY,
            u_max: f64::NEG_INFINITY,
            v_min: f64::INFINITY,
            v_max: f64::NEG_INFINITY,
            visible: 0,
            covered: 0
        };
        n
    ];
    let mut hits: Vec<(f64, Option<usize>, f64)> = Vec::with_capacity(n + occluders.len());
    for col in 0..k.width {
        let angle = k.column_angle(col as f64 + 0.5);
        let dir = world_from_camera.rotation * Vector2::new(angle.cos(), angle.sin());
        hits.clear();
        for (i, l) in map.landmarks().iter().enumerate() {
            if let Some(t) = l.footprint.ray_distance(origin, dir) {
                hits.push((t, Some(i), l.height));
            }
        }
        for o in occluders {
            if let Some(t) = ray_circle(origin, dir, o.center, o.radius) {
                hits.push((t, None, o.height));
            }
        }
        hits.sort_by(|a, b| a.0.total_cmp(&b.0));
        // Depth along the optical axis of this column's ray at distance t.
        let axial = angle.cos();
        let mut top_so_far = f64::INFINITY; // pixel row of the highest top seen so far (rows grow down)
        for &(t, who, height) in &hits {
            let z = (t * axial).max(1e-6);
            let v_top = k.cy - k.fy * (height - mount) / z;
            let v_bottom = (k.cy + k.fy * mount / z).min(k.height as f64);
            if let Some(i) = who {
                acc[i].covered += 1;
                let bottom = v_bottom.min(top_so_far);
                let top = v_top.max(0.0);
                if bottom > top + 0.5 && top < k.height as f64 {
                    let a = &mut acc[i];
                    a.visible += 1;
                    a.u_min = a.u_min.min(col as f64);
                    a.u_max = a.u_max.max(col as f64 + 1.0);
                    a.v_min = a.v_min.min(top);
                    a.v_max = a.v_max.max(bottom);
                }
            }
            top_so_far = top_so_far.min(v_top);
            if top_so_far <= 0.0 {
                break;
            }
        }
    }
    let camera_from_world = world_from_camera.inverse();
    acc.iter()
        .enumerate()
        .filter(|(_, a)| a.visible > 0)
        .map(|(i, a)| {
            let l = &map.landmarks()[i];
            let c = camera_from_world * l.footprint.centroid();
            // Floor frame (x forward, y left) to optical (x right, y down, z forward).
            let center_optical = [-c.y, mount - 0.5 * l.height, c.x];
            ModalBox {
                landmark: i,
                u_min: a.u_min,
                u_max: a.u_max,
                v_min: a.v_min,
                v_max: a.v_max,
                center_optical,
                visible_fraction: a.visible as f64 / a.covered.max(1) as f64,
            }
        })
        .collect()
}

fn ray_circle(origin: Point2<f64>, dir: Vector2<f64>, c: Point2<f64>, r: f64) -> Option<f64> {
    let oc = origin - c;
    let b = oc.dot(&dir);
    let disc = b * b - (oc.norm_squared() - r * r);
    if disc < 0.0 {
        return None;
    }
    let t = -b - disc.sqrt();
    (t >= 0.0).then_some(t)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map() -> Map {
        Map::from_toml(crate::THREE_BOXES_TOML).expect("embedded")
    }

    #[test]
    fn intrinsics_follow_the_field_of_view() {
        let k = Intrinsics::from_camera(&map().camera);
        assert!((k.column_angle(0.0) - 28.5_f64.to_radians()).abs() < 1e-9);
        assert!((k.angle_column(k.column_angle(100.0)) - 100.0).abs() < 1e-9);
    }

    #[test]
    fn a_box_straight_ahead_is_centred_and_whole() {
        let m = map();
        // Camera 3 m south of the red box, looking north.
        let pose = Isometry2::new(Vector2::new(0.0, -3.0), std::f64::consts::FRAC_PI_2);
        let boxes = modal_boxes(&m, &pose, &[]);
        let red = boxes.iter().find(|b| b.landmark == 0).expect("red visible");
        assert!(
            (0.5 * (red.u_min + red.u_max) - 320.0).abs() < 2.0,
            "{red:?}"
        );
        assert!((red.visible_fraction - 1.0).abs() < 1e-12);
        assert!((red.center_optical[2] - 3.0).abs() < 1e-9 && red.center_optical[0].abs() < 1e-9);
        // 0.6 m wide at 2.8 m (near face): about 2·atan(0.3/2.8)·fx pixels.
        let fx = Intrinsics::from_camera(&m.camera).fx;
        let want = 2.0 * fx * (0.3f64 / 2.8).tan();
        assert!(
            ((red.u_max - red.u_min) - want).abs() < 3.0,
            "{} vs {want}",
            red.u_max - red.u_min
        );
    }

    #[test]
    fn a_person_in_front_hides_a_box() {
        let m = map();
        let pose = Isometry2::new(Vector2::new(0.0, -3.0), std::f64::consts::FRAC_PI_2);
        let person = Occluder {
            center: Point2::new(0.0, -2.0),
            radius: 0.3,
            height: 1.7,
        };
        let boxes = modal_boxes(&m, &pose, &[person]);
        assert!(boxes.iter().all(|b| b.landmark != 0), "{boxes:?}");
    }
}
