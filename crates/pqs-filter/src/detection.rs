//! What a detector reports for one frame.

/// An axis-aligned box in pixels (columns `u`, rows `v`), edges as reported.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PixelBox {
    /// Left edge.
    pub u_min: f64,
    /// Top edge.
    pub v_min: f64,
    /// Right edge.
    pub u_max: f64,
    /// Bottom edge.
    pub v_max: f64,
}

impl PixelBox {
    /// From a centre and a size (vision_msgs `BoundingBox2D`).
    pub fn from_center_size(cx: f64, cy: f64, w: f64, h: f64) -> PixelBox {
        PixelBox {
            u_min: cx - 0.5 * w,
            v_min: cy - 0.5 * h,
            u_max: cx + 0.5 * w,
            v_max: cy + 0.5 * h,
        }
    }
}

/// One detected landmark: its id, the box of its *visible* part (modal, as a real detector
/// reports it), an optional centre estimate in the camera optical frame (x right, y down,
/// z forward, m) and the detector's score.
#[derive(Debug, Clone, PartialEq)]
pub struct Detection {
    /// Landmark id as in the map.
    pub landmark: String,
    /// Visible part, pixels.
    pub bbox: PixelBox,
    /// Centre of the landmark in the optical frame, m; `None` when the detector gives no depth.
    pub center_optical: Option<[f64; 3]>,
    /// Detector confidence in `[0, 1]`.
    pub score: f64,
}
