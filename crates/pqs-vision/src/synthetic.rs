//! Painted RGB-D frames for tests and benchmarks: flat boxes on a wall and floor, each box with
//! a lit and a shaded face (as a box seen across a corner), later boxes in front.

use crate::{ColorImage, DepthImage, VisionError};

/// A rectangle to paint: colour, pixel edges (right and bottom exclusive) and depth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaintedBox {
    /// Colour of the lit face, RGB.
    pub rgb: [u8; 3],
    /// Left column.
    pub x0: usize,
    /// Top row.
    pub y0: usize,
    /// Right column (exclusive).
    pub x1: usize,
    /// Bottom row (exclusive).
    pub y1: usize,
    /// Depth of its surface, m.
    pub depth_m: f64,
}

/// A painted frame: `rgb8` and `16UC1` millimetres, rows without padding.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// RGB bytes, row-major.
    pub rgb: Vec<u8>,
    /// Depth in millimetres, row-major (0 = no return).
    pub depth_mm: Vec<u16>,
    /// The depth as little-endian bytes.
    pub depth_bytes: Vec<u8>,
}

impl Frame {
    /// The colour view.
    pub fn color(&self) -> Result<ColorImage<'_>, VisionError> {
        ColorImage::from_ros(&self.rgb, self.width, self.height, 3 * self.width, "rgb8")
    }

    /// The depth view.
    pub fn depth(&self) -> Result<DepthImage<'_>, VisionError> {
        DepthImage::from_ros(
            &self.depth_bytes,
            self.width,
            self.height,
            2 * self.width,
            "16UC1",
            0,
        )
    }
}

/// Paints `boxes` (in order, later in front) over a grey wall (upper half, 6 m) and floor.
pub fn paint(width: u32, height: u32, boxes: &[PaintedBox]) -> Frame {
    let (w, h) = (width as usize, height as usize);
    let mut rgb = vec![0u8; 3 * w * h];
    let mut depth_mm = vec![0u16; w * h];
    for y in 0..h {
        let floor = y >= h / 2;
        let (c, mm) = if floor {
            // Nearer towards the bottom of the image.
            let t = (y - h / 2) as f64 / (h / 2).max(1) as f64;
            ([120, 114, 104], (6000.0 / (1.0 + 5.0 * t)) as u16)
        } else {
            ([186, 186, 180], 6000)
        };
        for x in 0..w {
            rgb[3 * (y * w + x)..3 * (y * w + x) + 3].copy_from_slice(&c);
            depth_mm[y * w + x] = mm;
        }
    }
    for b in boxes {
        let split = b.x0 + (b.x1.saturating_sub(b.x0)) * 3 / 5;
        let mm = (b.depth_m * 1000.0).round().clamp(0.0, 65535.0) as u16;
        for y in b.y0..b.y1.min(h) {
            for x in b.x0..b.x1.min(w) {
                // The right face is in shadow: 55 % of the lit colour.
                let c = if x < split {
                    b.rgb
                } else {
                    b.rgb.map(|v| (f64::from(v) * 0.55) as u8)
                };
                rgb[3 * (y * w + x)..3 * (y * w + x) + 3].copy_from_slice(&c);
                depth_mm[y * w + x] = mm;
            }
        }
    }
    let depth_bytes = depth_mm.iter().flat_map(|v| v.to_le_bytes()).collect();
    Frame {
        width,
        height,
        rgb,
        depth_mm,
        depth_bytes,
    }
}

/// Colours of the three-box map's landmarks (`r`, `g`, `b`), RGB.
pub const THREE_BOXES_COLOURS: [[u8; 3]; 3] =
    [[0xd6, 0x27, 0x28], [0x2c, 0xa0, 0x2c], [0x1f, 0x77, 0xb4]];

/// A 640×480 frame of the three boxes as the robot sees them from about 2–4 m, the red one
/// partly behind the blue one.
pub fn three_boxes_640x480() -> Frame {
    let [r, g, b] = THREE_BOXES_COLOURS;
    paint(
        640,
        480,
        &[
            PaintedBox {
                rgb: g,
                x0: 470,
                y0: 215,
                x1: 540,
                y1: 290,
                depth_m: 4.1,
            },
            PaintedBox {
                rgb: r,
                x0: 60,
                y0: 190,
                x1: 230,
                y1: 330,
                depth_m: 2.6,
            },
            PaintedBox {
                rgb: b,
                x0: 200,
                y0: 150,
                x1: 420,
                y1: 340,
                depth_m: 2.2,
            },
        ],
    )
}
