//! Binary morphology with a square structuring element, on masks of 0/1 bytes.
//!
//! Written here rather than taken from `imageproc::morphology`: imageproc's operators work by a
//! distance transform of a whole `GrayImage` (two full passes with per-pixel branches), while
//! a square element is separable and, on 0/1 bytes, each pass is an AND (erosion) or OR
//! (dilation) of shifted row slices that the compiler vectorises. With three landmarks and an
//! opening plus a closing per landmark that is the difference between fitting the 3.3 ms frame
//! budget and not: `cargo bench -p pqs-vision --bench segment` times the same opening, closing
//! and labelling of three full 640×480 masks at 38.5 ms with imageproc and 2.7 ms here (one
//! loaded core), and `tests/imageproc_reference.rs` checks that both give the same masks. Pixels outside the mask count as "anything": erosion does not eat a region
//! cut by the border, dilation does not grow from it.

/// Erodes (`and = true`) or dilates (`and = false`) along rows, radius `r` px.
fn pass_rows(src: &[u8], dst: &mut [u8], width: usize, r: usize, and: bool) {
    for (s, d) in src.chunks_exact(width).zip(dst.chunks_exact_mut(width)) {
        d.copy_from_slice(s);
        for k in 1..=r.min(width.saturating_sub(1)) {
            let n = width - k;
            if and {
                // Left neighbour at distance k, then right neighbour.
                d[k..].iter_mut().zip(&s[..n]).for_each(|(o, v)| *o &= *v);
                d[..n].iter_mut().zip(&s[k..]).for_each(|(o, v)| *o &= *v);
            } else {
                d[k..].iter_mut().zip(&s[..n]).for_each(|(o, v)| *o |= *v);
                d[..n].iter_mut().zip(&s[k..]).for_each(|(o, v)| *o |= *v);
            }
        }
    }
}

/// Erodes or dilates along columns, radius `r` px.
fn pass_cols(src: &[u8], dst: &mut [u8], width: usize, r: usize, and: bool) {
    dst.copy_from_slice(src);
    let height = src.len() / width.max(1);
    for k in 1..=r.min(height.saturating_sub(1)) {
        let off = k * width;
        let n = src.len() - off;
        if and {
            dst[off..]
                .iter_mut()
                .zip(&src[..n])
                .for_each(|(o, v)| *o &= *v);
            dst[..n]
                .iter_mut()
                .zip(&src[off..])
                .for_each(|(o, v)| *o &= *v);
        } else {
            dst[off..]
                .iter_mut()
                .zip(&src[..n])
                .for_each(|(o, v)| *o |= *v);
            dst[..n]
                .iter_mut()
                .zip(&src[off..])
                .for_each(|(o, v)| *o |= *v);
        }
    }
}

/// One erosion or dilation of `mask` (`width` px per row) in place; `scratch` is resized.
fn apply(mask: &mut [u8], width: usize, r: usize, and: bool, scratch: &mut Vec<u8>) {
    if r == 0 || width == 0 {
        return;
    }
    scratch.resize(mask.len(), 0);
    pass_rows(mask, scratch, width, r, and);
    pass_cols(scratch, mask, width, r, and);
}

/// Erosion by a `(2r+1)²` square, in place.
pub fn erode(mask: &mut [u8], width: usize, r: usize, scratch: &mut Vec<u8>) {
    apply(mask, width, r, true, scratch);
}

/// Dilation by a `(2r+1)²` square, in place.
pub fn dilate(mask: &mut [u8], width: usize, r: usize, scratch: &mut Vec<u8>) {
    apply(mask, width, r, false, scratch);
}

/// Opening (erosion then dilation): removes specks and lines thinner than `2r+1` px.
pub fn open(mask: &mut [u8], width: usize, r: usize, scratch: &mut Vec<u8>) {
    erode(mask, width, r, scratch);
    dilate(mask, width, r, scratch);
}

/// Closing (dilation then erosion): fills holes and gaps narrower than `2r+1` px.
pub fn close(mask: &mut [u8], width: usize, r: usize, scratch: &mut Vec<u8>) {
    dilate(mask, width, r, scratch);
    erode(mask, width, r, scratch);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mask(rows: &[&str]) -> (Vec<u8>, usize) {
        let w = rows[0].len();
        let m = rows
            .iter()
            .flat_map(|r| r.bytes().map(|b| u8::from(b == b'#')))
            .collect();
        (m, w)
    }

    fn text(m: &[u8], w: usize) -> Vec<String> {
        m.chunks(w)
            .map(|r| r.iter().map(|&v| if v == 1 { '#' } else { '.' }).collect())
            .collect()
    }

    #[test]
    fn opening_removes_specks_and_keeps_blocks() {
        let (mut m, w) = mask(&[
            "#.........",
            "...####...",
            "...####.#.",
            "...####...",
            "..........",
        ]);
        open(&mut m, w, 1, &mut Vec::new());
        assert_eq!(
            text(&m, w),
            [
                "..........",
                "...####...",
                "...####...",
                "...####...",
                ".........."
            ]
        );
    }

    #[test]
    fn closing_fills_a_hole() {
        let (mut m, w) = mask(&["#####", "##.##", "#####", "#####"]);
        close(&mut m, w, 1, &mut Vec::new());
        assert!(m.iter().all(|&v| v == 1), "{:?}", text(&m, w));
    }

    #[test]
    fn borders_do_not_erode() {
        let (mut m, w) = mask(&["###..", "###..", "###.."]);
        let before = m.clone();
        open(&mut m, w, 1, &mut Vec::new());
        assert_eq!(m, before);
    }

    #[test]
    fn tiny_masks_do_not_panic() {
        for (w, h) in [(1, 1), (1, 5), (5, 1), (2, 2)] {
            let mut m = vec![1u8; w * h];
            open(&mut m, w, 2, &mut Vec::new());
            close(&mut m, w, 3, &mut Vec::new());
        }
        let mut empty: Vec<u8> = Vec::new();
        open(&mut empty, 0, 1, &mut Vec::new());
    }
}
