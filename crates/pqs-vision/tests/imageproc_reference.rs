//! The hand-written morphology and labelling against `imageproc` on random masks: the same
//! opened and closed masks (square element = L∞ ball), the same components.

use image::{GrayImage, Luma};
use imageproc::distance_transform::Norm;
use imageproc::region_labelling::{Connectivity, connected_components};
use pqs_vision::components::Labeller;
use pqs_vision::morphology;
use roc_core::synthetic::SplitMix64;

/// A `w`×`h` 0/1 mask of random rectangles and specks.
fn random_mask(rng: &mut SplitMix64, w: usize, h: usize) -> Vec<u8> {
    let mut m = vec![0u8; w * h];
    for _ in 0..(rng.next_u64() % 6) {
        let (x0, y0) = ((rng.next_u64() as usize) % w, (rng.next_u64() as usize) % h);
        let (bw, bh) = (
            1 + (rng.next_u64() as usize) % 20,
            1 + (rng.next_u64() as usize) % 15,
        );
        for y in y0..(y0 + bh).min(h) {
            for x in x0..(x0 + bw).min(w) {
                m[y * w + x] = 1;
            }
        }
    }
    for _ in 0..(rng.next_u64() % 40) {
        let i = (rng.next_u64() as usize) % (w * h);
        m[i] ^= 1;
    }
    m
}

fn gray(m: &[u8], w: usize, h: usize) -> GrayImage {
    GrayImage::from_raw(w as u32, h as u32, m.iter().map(|&v| v * 255).collect()).expect("size")
}

fn ours(img: &GrayImage) -> Vec<u8> {
    img.as_raw().iter().map(|&v| u8::from(v != 0)).collect()
}

#[test]
fn opening_and_closing_match_imageproc() {
    let mut rng = SplitMix64::new(5);
    for case in 0..300 {
        let (w, h) = (
            1 + (rng.next_u64() % 50) as usize,
            1 + (rng.next_u64() % 40) as usize,
        );
        let m = random_mask(&mut rng, w, h);
        for r in 1..=3u8 {
            let mut open = m.clone();
            morphology::open(&mut open, w, r.into(), &mut Vec::new());
            let want = ours(&imageproc::morphology::open(&gray(&m, w, h), Norm::LInf, r));
            assert_eq!(open, want, "open case {case} {w}×{h} r {r}");
            let mut close = m.clone();
            morphology::close(&mut close, w, r.into(), &mut Vec::new());
            let want = ours(&imageproc::morphology::close(
                &gray(&m, w, h),
                Norm::LInf,
                r,
            ));
            assert_eq!(close, want, "close case {case} {w}×{h} r {r}");
        }
    }
}

#[test]
fn components_match_imageproc() {
    let mut rng = SplitMix64::new(9);
    let mut labeller = Labeller::default();
    for case in 0..300 {
        let (w, h) = (
            1 + (rng.next_u64() % 50) as usize,
            1 + (rng.next_u64() % 40) as usize,
        );
        let m = random_mask(&mut rng, w, h);
        labeller.label(&m, w);
        let mut got: Vec<_> = labeller
            .components
            .iter()
            .map(|c| (c.area, c.x0, c.y0, c.x1, c.y1))
            .collect();
        got.sort();
        let labels = connected_components(&gray(&m, w, h), Connectivity::Eight, Luma([0u8]));
        let mut by_label = std::collections::BTreeMap::<u32, (u32, u32, u32, u32, u32)>::new();
        for (x, y, p) in labels.enumerate_pixels() {
            if p[0] == 0 {
                continue;
            }
            let e = by_label.entry(p[0]).or_insert((0, x, y, x + 1, y + 1));
            e.0 += 1;
            e.1 = e.1.min(x);
            e.2 = e.2.min(y);
            e.3 = e.3.max(x + 1);
            e.4 = e.4.max(y + 1);
        }
        let mut want: Vec<_> = by_label.into_values().collect();
        want.sort();
        assert_eq!(got, want, "case {case} {w}×{h}");
    }
}
