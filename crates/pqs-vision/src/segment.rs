//! The segmenter: per landmark colour a hue/saturation mask, opening and closing, connected
//! components, the box of the visible part and its depth.

use pqs_filter::{Detection, PixelBox};
use roc_core::Map;
use roc_core::camera::Intrinsics;

use crate::VisionError;
use crate::components::Labeller;
use crate::frame::{ColorEncoding, ColorImage, DepthImage};
use crate::morphology;

/// Bits kept per colour channel in the classification table (64³ entries of one byte).
const LUT_BITS: u32 = 6;

/// One landmark to look for.
#[derive(Debug, Clone, PartialEq)]
pub struct Target {
    /// Landmark id, as detections name it.
    pub landmark: String,
    /// Its colour, RGB bytes.
    pub rgb: [u8; 3],
    /// Added to the median depth of the visible surface to reach the landmark's centre, m.
    pub depth_offset_m: f64,
}

/// Tolerances of the segmentation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentOptions {
    /// Pixels less saturated than this (`(max − min) / max`, 0–1) belong to no landmark.
    pub min_saturation: f32,
    /// Pixels darker than this (`max` of R, G, B, 0–255) belong to no landmark.
    pub min_value: u8,
    /// A pixel matches a target whose hue is within this many degrees.
    pub hue_tolerance_deg: f32,
    /// Radius of the opening's square element, px (removes specks thinner than `2r+1`).
    pub open_radius: usize,
    /// Radius of the closing's square element, px (fills gaps narrower than `2r+1`).
    pub close_radius: usize,
    /// Components smaller than this are noise, px.
    pub min_pixels: u32,
    /// Components smaller than this share of the landmark's largest one are noise.
    pub min_component_share: f32,
    /// Boxes narrower than this are not reported, px.
    pub min_width_px: u32,
    /// Fewer valid depth samples than this give no depth.
    pub min_depth_samples: usize,
    /// At most about this many depth pixels are sampled per landmark (a regular grid).
    pub max_depth_samples: usize,
}

impl Default for SegmentOptions {
    fn default() -> Self {
        SegmentOptions {
            min_saturation: 0.35,
            min_value: 24,
            hue_tolerance_deg: 20.0,
            open_radius: 1,
            close_radius: 2,
            min_pixels: 24,
            min_component_share: 0.02,
            min_width_px: 3,
            min_depth_samples: 8,
            max_depth_samples: 4096,
        }
    }
}

/// What the segmentation found of one target in one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    /// Index into [`Segmenter::targets`].
    pub target: usize,
    /// Bounding box of the visible part, pixels (right and bottom edges exclusive).
    pub bbox: PixelBox,
    /// Pixels of the cleaned mask.
    pub pixels: u32,
    /// Median depth of the visible surface, m (`None` without a usable depth image).
    pub surface_depth_m: Option<f64>,
    /// The landmark centre in the optical frame (x right, y down, z forward), m.
    pub center_optical: Option<[f64; 3]>,
}

/// Hue (degrees, 0–360), saturation (0–1) and value (0–255) of an RGB colour.
fn hsv(rgb: [u8; 3]) -> (f32, f32, u8) {
    let [r, g, b] = rgb.map(f32::from);
    let max = r.max(g).max(b);
    let min = r.min(g).min(b);
    let c = max - min;
    let sat = if max > 0.0 { c / max } else { 0.0 };
    let hue = if c <= 0.0 {
        0.0
    } else if max == r {
        60.0 * ((g - b) / c).rem_euclid(6.0)
    } else if max == g {
        60.0 * ((b - r) / c + 2.0)
    } else {
        60.0 * ((r - g) / c + 4.0)
    };
    (hue, sat, max as u8)
}

fn hue_distance(a: f32, b: f32) -> f32 {
    let d = (a - b).abs() % 360.0;
    d.min(360.0 - d)
}

/// Hues closer than this, degrees, are taken for one another: measured on the three-box loops
/// with images, a green box recoloured 4° from the red one was missed in 2 frames of 300, and
/// one of the red's own hue was named red in 118.
pub const CONFUSABLE_HUE_DEG: f32 = 3.0;

/// Finds landmarks by colour in RGB-D frames. Keeps its buffers between frames.
#[derive(Debug, Clone)]
pub struct Segmenter {
    targets: Vec<Target>,
    options: SegmentOptions,
    intrinsics: Intrinsics,
    /// Quantised RGB → target index + 1 (0 = none).
    lut: Vec<u8>,
    labels: Vec<u8>,
    mask: Vec<u8>,
    scratch: Vec<u8>,
    labeller: Labeller,
    samples: Vec<f32>,
    segments: Vec<Segment>,
}

impl Segmenter {
    /// A segmenter for `targets` (at most 255; a target whose colour is too grey to tell from
    /// the floor is never found), with the camera's `intrinsics` for the centres.
    pub fn new(targets: Vec<Target>, intrinsics: Intrinsics, options: SegmentOptions) -> Self {
        let mut targets = targets;
        targets.truncate(255);
        let hues: Vec<Option<f32>> = targets
            .iter()
            .map(|t| {
                let (h, s, v) = hsv(t.rgb);
                (s >= options.min_saturation && v >= options.min_value).then_some(h)
            })
            .collect();
        let n = 1usize << LUT_BITS;
        let mut lut = vec![0u8; n * n * n];
        let centre = |q: usize| ((q << (8 - LUT_BITS)) | (1 << (7 - LUT_BITS))) as u8;
        for r in 0..n {
            for g in 0..n {
                for b in 0..n {
                    let (h, s, v) = hsv([centre(r), centre(g), centre(b)]);
                    if s < options.min_saturation || v < options.min_value {
                        continue;
                    }
                    let best = hues
                        .iter()
                        .enumerate()
                        .filter_map(|(i, th)| th.map(|th| (i, hue_distance(h, th))))
                        .filter(|&(_, d)| d <= options.hue_tolerance_deg)
                        .min_by(|a, b| a.1.total_cmp(&b.1));
                    if let Some((i, _)) = best {
                        lut[(r << (2 * LUT_BITS)) | (g << LUT_BITS) | b] = (i + 1) as u8;
                    }
                }
            }
        }
        Segmenter {
            targets,
            options,
            intrinsics,
            lut,
            labels: Vec::new(),
            mask: Vec::new(),
            scratch: Vec::new(),
            labeller: Labeller::default(),
            samples: Vec::new(),
            segments: Vec::new(),
        }
    }

    /// A segmenter for the landmarks of `map` that have a colour; the depth offset of each is
    /// half the square root of its footprint area (the front surface is about that much nearer
    /// than the centroid).
    pub fn for_map(map: &Map, intrinsics: Intrinsics, options: SegmentOptions) -> Self {
        let targets = map
            .landmarks()
            .iter()
            .filter_map(|l| {
                l.color.map(|rgb| Target {
                    landmark: l.id.clone(),
                    rgb,
                    depth_offset_m: 0.5 * l.footprint.area().sqrt(),
                })
            })
            .collect();
        Segmenter::new(targets, intrinsics, options)
    }

    /// Why landmarks of `map` cannot be told apart by colour, in words: a landmark with no
    /// colour, or one too grey to tell from the floor, is never found; two whose hues lie
    /// within [`CONFUSABLE_HUE_DEG`] of each other are taken for one another.
    pub fn colour_problems(map: &Map, options: &SegmentOptions) -> Vec<String> {
        let hue = |rgb: [u8; 3]| {
            let (h, s, v) = hsv(rgb);
            (s >= options.min_saturation && v >= options.min_value).then_some(h)
        };
        let lm = map.landmarks();
        let mut out: Vec<String> = lm
            .iter()
            .filter(|l| l.color.and_then(hue).is_none())
            .map(|l| {
                format!(
                    "landmark {:?} has no colour the segmentation can find (none, or too grey): it is never seen in images",
                    l.id
                )
            })
            .collect();
        for (i, a) in lm.iter().enumerate() {
            for b in &lm[i + 1..] {
                if let (Some(ha), Some(hb)) = (a.color.and_then(hue), b.color.and_then(hue))
                    && hue_distance(ha, hb) < CONFUSABLE_HUE_DEG
                {
                    out.push(format!(
                        "landmarks {:?} and {:?} have hues {:.0}° apart: images take one for the other",
                        a.id,
                        b.id,
                        hue_distance(ha, hb)
                    ));
                }
            }
        }
        out
    }

    /// The targets, in index order.
    pub fn targets(&self) -> &[Target] {
        &self.targets
    }

    /// The intrinsics used for centres.
    pub fn intrinsics(&self) -> Intrinsics {
        self.intrinsics
    }

    /// Uses new intrinsics (a camera info message changed them).
    pub fn set_intrinsics(&mut self, intrinsics: Intrinsics) {
        self.intrinsics = intrinsics;
    }

    /// Segments one frame; `depth`, when given, must be registered (same size).
    pub fn segment(
        &mut self,
        color: &ColorImage<'_>,
        depth: Option<&DepthImage<'_>>,
    ) -> Result<&[Segment], VisionError> {
        if let Some(d) = depth
            && (d.width() != color.width() || d.height() != color.height())
        {
            return Err(VisionError::NotRegistered {
                width: color.width(),
                height: color.height(),
                depth_width: d.width(),
                depth_height: d.height(),
            });
        }
        let (w, h) = (color.width() as usize, color.height() as usize);
        let n = self.targets.len();
        // Per target: x0, y0, x1, y1 of its raw pixels, and their count.
        let mut boxes = vec![[usize::MAX, usize::MAX, 0, 0]; n];
        let mut counts = vec![0u32; n];
        self.labels.resize(w * h, 0);
        for y in 0..h {
            let row = color.row(y);
            let labels = &mut self.labels[y * w..(y + 1) * w];
            match color.encoding() {
                ColorEncoding::Rgb8 => classify_row::<3, 0, 2>(row, &self.lut, labels),
                ColorEncoding::Bgr8 => classify_row::<3, 2, 0>(row, &self.lut, labels),
                ColorEncoding::Rgba8 => classify_row::<4, 0, 2>(row, &self.lut, labels),
                ColorEncoding::Bgra8 => classify_row::<4, 2, 0>(row, &self.lut, labels),
            }
            // Box and count per run of one label (a box close up fills whole rows: one
            // update per run, not per pixel).
            let mut x = 0;
            while x < w {
                let l = labels[x];
                if l == 0 {
                    x += 1;
                    continue;
                }
                let start = x;
                while x < w && labels[x] == l {
                    x += 1;
                }
                let t = usize::from(l - 1);
                let b = &mut boxes[t];
                b[0] = b[0].min(start);
                b[1] = b[1].min(y);
                b[2] = b[2].max(x);
                b[3] = b[3].max(y + 1);
                counts[t] += (x - start) as u32;
            }
        }
        self.segments.clear();
        let o = self.options;
        let pad = o.open_radius + o.close_radius + 1;
        for t in 0..n {
            if counts[t] < o.min_pixels {
                continue;
            }
            let [bx0, by0, bx1, by1] = boxes[t];
            let (rx0, ry0) = (bx0.saturating_sub(pad), by0.saturating_sub(pad));
            let (rx1, ry1) = ((bx1 + pad).min(w), (by1 + pad).min(h));
            let rw = rx1 - rx0;
            let want = (t + 1) as u8;
            self.mask.clear();
            for y in ry0..ry1 {
                let labels = &self.labels[y * w + rx0..y * w + rx1];
                self.mask
                    .extend(labels.iter().map(|&l| u8::from(l == want)));
            }
            morphology::open(&mut self.mask, rw, o.open_radius, &mut self.scratch);
            morphology::close(&mut self.mask, rw, o.close_radius, &mut self.scratch);
            self.labeller.label(&self.mask, rw);
            let comps = &self.labeller.components;
            let largest = comps.iter().map(|c| c.area).max().unwrap_or(0);
            let floor = o
                .min_pixels
                .max((o.min_component_share * largest as f32).ceil() as u32);
            let keep: Vec<bool> = comps.iter().map(|c| c.area >= floor).collect();
            let mut bbox = [u32::MAX, u32::MAX, 0, 0];
            let mut area = 0u32;
            for (c, _) in comps.iter().zip(&keep).filter(|(_, k)| **k) {
                bbox = [
                    bbox[0].min(c.x0),
                    bbox[1].min(c.y0),
                    bbox[2].max(c.x1),
                    bbox[3].max(c.y1),
                ];
                area += c.area;
            }
            if area == 0 || bbox[2] - bbox[0] < o.min_width_px {
                continue;
            }
            let surface = depth.and_then(|d| {
                let stride = ((f64::from(area) / o.max_depth_samples.max(1) as f64)
                    .sqrt()
                    .ceil() as usize)
                    .max(1);
                self.samples.clear();
                let runs = &self.labeller.runs;
                let run_comp = &self.labeller.run_component;
                for (r, &c) in runs.iter().zip(run_comp) {
                    if !keep[c as usize] || !(r.y as usize).is_multiple_of(stride) {
                        continue;
                    }
                    let y = ry0 + r.y as usize;
                    for x in (r.x0 as usize..r.x1 as usize).step_by(stride) {
                        if let Some(z) = d.depth_m(rx0 + x, y) {
                            self.samples.push(z);
                        }
                    }
                }
                median(&mut self.samples, o.min_depth_samples)
            });
            let bbox = PixelBox {
                u_min: (rx0 + bbox[0] as usize) as f64,
                v_min: (ry0 + bbox[1] as usize) as f64,
                u_max: (rx0 + bbox[2] as usize) as f64,
                v_max: (ry0 + bbox[3] as usize) as f64,
            };
            let k = &self.intrinsics;
            let center_optical = surface.map(|z_surface| {
                let z = z_surface + self.targets[t].depth_offset_m;
                let (u, v) = (
                    0.5 * (bbox.u_min + bbox.u_max),
                    0.5 * (bbox.v_min + bbox.v_max),
                );
                [(u - k.cx) / k.fx * z, (v - k.cy) / k.fy * z, z]
            });
            self.segments.push(Segment {
                target: t,
                bbox,
                pixels: area,
                surface_depth_m: surface,
                center_optical,
            });
        }
        Ok(&self.segments)
    }

    /// Segments one frame into detections (replacing `out`'s contents), as the detection path
    /// would have them: id, visible box, centre when the depth allows, score from how well the
    /// mask fills its box.
    pub fn detections(
        &mut self,
        color: &ColorImage<'_>,
        depth: Option<&DepthImage<'_>>,
        out: &mut Vec<Detection>,
    ) -> Result<(), VisionError> {
        out.clear();
        self.segment(color, depth)?;
        for s in &self.segments {
            let b = s.bbox;
            let fill = f64::from(s.pixels) / ((b.u_max - b.u_min) * (b.v_max - b.v_min)).max(1.0);
            out.push(Detection {
                landmark: self.targets[s.target].landmark.clone(),
                bbox: b,
                center_optical: s.center_optical,
                score: (0.5 + 0.5 * fill).clamp(0.0, 1.0),
            });
        }
        Ok(())
    }
}

/// Classifies one row of pixels (`BPP` bytes each, red at `R`, blue at `B`) through the table.
#[inline]
fn classify_row<const BPP: usize, const R: usize, const B: usize>(
    row: &[u8],
    lut: &[u8],
    labels: &mut [u8],
) {
    let shift = 8 - LUT_BITS;
    for (px, l) in row.chunks_exact(BPP).zip(labels.iter_mut()) {
        let i = (usize::from(px[R] >> shift) << (2 * LUT_BITS))
            | (usize::from(px[1] >> shift) << LUT_BITS)
            | usize::from(px[B] >> shift);
        *l = lut[i];
    }
}

/// The median of `samples` (reordered), m; `None` with fewer than `min` samples.
fn median(samples: &mut [f32], min: usize) -> Option<f64> {
    if samples.len() < min.max(1) {
        return None;
    }
    let mid = samples.len() / 2;
    let (_, m, _) = samples.select_nth_unstable_by(mid, f32::total_cmp);
    Some(f64::from(*m))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::{PaintedBox, paint};

    fn intrinsics() -> Intrinsics {
        Intrinsics::from_camera(&roc_core::map::Camera::default())
    }

    /// Regression: two landmarks of one colour were segmented as one (best 96 → 43 % on the
    /// three boxes), and a grey one was never found, without a word.
    #[test]
    fn colours_images_cannot_tell_apart_are_named() {
        let options = SegmentOptions::default();
        let three = roc_core::Map::from_toml(roc_core::THREE_BOXES_TOML).expect("map");
        assert!(Segmenter::colour_problems(&three, &options).is_empty());
        let text = roc_core::THREE_BOXES_TOML
            .replacen("#2ca02c", "#d62728", 1)
            .replacen("#1f77b4", "#8a8a8a", 1);
        let problems =
            Segmenter::colour_problems(&roc_core::Map::from_toml(&text).expect("map"), &options);
        assert_eq!(problems.len(), 2, "{problems:?}");
        assert!(
            problems.iter().any(|p| p.contains("\"b\" has no colour")),
            "{problems:?}"
        );
        assert!(
            problems.iter().any(|p| p.contains("\"r\" and \"g\"")),
            "{problems:?}"
        );
    }

    fn targets() -> Vec<Target> {
        [("r", [0xd6, 0x27, 0x28]), ("g", [0x2c, 0xa0, 0x2c])]
            .into_iter()
            .map(|(id, rgb)| Target {
                landmark: id.into(),
                rgb,
                depth_offset_m: 0.2,
            })
            .collect()
    }

    #[test]
    fn hues_of_the_map_colours() {
        let (h, s, _) = hsv([0x2c, 0xa0, 0x2c]);
        assert!((h - 120.0).abs() < 0.5 && s > 0.7);
        let (h, _, _) = hsv([0xd6, 0x27, 0x28]);
        assert!(hue_distance(h, 0.0) < 2.0, "{h}");
        assert!(hue_distance(359.0, 1.0) - 2.0 < 1e-4);
    }

    #[test]
    fn boxes_and_depth_are_found() {
        let boxes = [
            PaintedBox {
                rgb: [0xd6, 0x27, 0x28],
                x0: 100,
                y0: 200,
                x1: 180,
                y1: 300,
                depth_m: 2.0,
            },
            PaintedBox {
                rgb: [0x2c, 0xa0, 0x2c],
                x0: 400,
                y0: 220,
                x1: 440,
                y1: 260,
                depth_m: 4.0,
            },
        ];
        let f = paint(640, 480, &boxes);
        let color = f.color().expect("valid");
        let depth = f.depth().expect("valid");
        let mut s = Segmenter::new(targets(), intrinsics(), SegmentOptions::default());
        let mut out = Vec::new();
        s.detections(&color, Some(&depth), &mut out)
            .expect("segments");
        assert_eq!(out.len(), 2, "{out:?}");
        let r = &out[0];
        assert_eq!(r.landmark, "r");
        assert_eq!(
            (r.bbox.u_min, r.bbox.v_min, r.bbox.u_max, r.bbox.v_max),
            (100.0, 200.0, 180.0, 300.0)
        );
        let c = r.center_optical.expect("depth");
        assert!((c[2] - 2.2).abs() < 1e-3, "{c:?}");
        assert!(c[0] < 0.0 && c[1] > 0.0);
        let g = &out[1];
        assert_eq!(g.landmark, "g");
        assert!((g.center_optical.expect("depth")[2] - 4.2).abs() < 1e-3);
        // Without depth: boxes, no centres.
        s.detections(&color, None, &mut out).expect("segments");
        assert_eq!(out.len(), 2);
        assert!(out.iter().all(|d| d.center_optical.is_none()));
    }

    #[test]
    fn a_box_split_by_an_occluder_keeps_both_parts() {
        let red = [0xd6, 0x27, 0x28];
        let boxes = [
            PaintedBox {
                rgb: red,
                x0: 100,
                y0: 200,
                x1: 300,
                y1: 300,
                depth_m: 3.0,
            },
            // A grey person in front, splitting it.
            PaintedBox {
                rgb: [70, 70, 80],
                x0: 180,
                y0: 100,
                x1: 220,
                y1: 480,
                depth_m: 2.0,
            },
        ];
        let f = paint(640, 480, &boxes);
        let mut s = Segmenter::new(targets(), intrinsics(), SegmentOptions::default());
        let segs = s
            .segment(&f.color().expect("valid"), Some(&f.depth().expect("valid")))
            .expect("segments");
        assert_eq!(segs.len(), 1);
        assert_eq!(segs[0].bbox.u_min, 100.0);
        assert_eq!(segs[0].bbox.u_max, 300.0);
        assert!((segs[0].surface_depth_m.expect("depth") - 3.0).abs() < 1e-3);
    }

    #[test]
    fn specks_and_grey_are_ignored() {
        let mut f = paint(64, 48, &[]);
        // Isolated saturated red pixels: removed by the opening.
        for (x, y) in [(5, 5), (30, 20), (31, 40)] {
            let i = (y * 64 + x) * 3;
            f.rgb[i..i + 3].copy_from_slice(&[220, 30, 30]);
        }
        let mut s = Segmenter::new(targets(), intrinsics(), SegmentOptions::default());
        let segs = s.segment(&f.color().expect("valid"), None).expect("ok");
        assert!(segs.is_empty(), "{segs:?}");
    }

    #[test]
    fn other_encodings_and_unregistered_depth() {
        let boxes = [PaintedBox {
            rgb: [0x2c, 0xa0, 0x2c],
            x0: 10,
            y0: 10,
            x1: 40,
            y1: 30,
            depth_m: 1.5,
        }];
        let f = paint(64, 48, &boxes);
        let bgra: Vec<u8> = f
            .rgb
            .chunks_exact(3)
            .flat_map(|p| [p[2], p[1], p[0], 255])
            .collect();
        let color = ColorImage::from_ros(&bgra, 64, 48, 256, "bgra8").expect("valid");
        let metres: Vec<u8> = f
            .depth_mm
            .iter()
            .flat_map(|&mm| (f32::from(mm) * 1e-3).to_le_bytes())
            .collect();
        let depth = DepthImage::from_ros(&metres, 64, 48, 256, "32FC1", 0).expect("valid");
        let mut s = Segmenter::new(targets(), intrinsics(), SegmentOptions::default());
        let segs = s.segment(&color, Some(&depth)).expect("ok");
        assert_eq!(segs.len(), 1);
        assert_eq!(segs[0].target, 1);
        assert!((segs[0].surface_depth_m.expect("depth") - 1.5).abs() < 1e-3);
        let small = vec![0u8; 32 * 24 * 2];
        let depth = DepthImage::from_ros(&small, 32, 24, 64, "16UC1", 0).expect("valid");
        assert!(matches!(
            s.segment(&color, Some(&depth)),
            Err(VisionError::NotRegistered { .. })
        ));
    }
}
