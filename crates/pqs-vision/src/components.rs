//! Connected components (8-connected) of a 0/1 mask, by runs.
//!
//! Written here rather than with `imageproc::region_labelling::connected_components`, which
//! labels every pixel into a `u32` image: a mask of a box is a few hundred horizontal runs, and
//! union–find over runs gives each component's area and bounding box without a label image
//! (`tests/imageproc_reference.rs` checks the components against imageproc's).

/// One horizontal run of set pixels: row, first column, one past the last column.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Run {
    /// Row.
    pub y: u32,
    /// First column.
    pub x0: u32,
    /// One past the last column.
    pub x1: u32,
}

/// A component: its area and bounding box in mask pixels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Component {
    /// Set pixels.
    pub area: u32,
    /// Left column (inclusive).
    pub x0: u32,
    /// Top row (inclusive).
    pub y0: u32,
    /// Right column (exclusive).
    pub x1: u32,
    /// Bottom row (exclusive).
    pub y1: u32,
}

/// Reused buffers of the labelling.
#[derive(Debug, Clone, Default)]
pub struct Labeller {
    /// Every run of the last mask, row by row.
    pub runs: Vec<Run>,
    /// The component (index into [`Labeller::components`]) of each run.
    pub run_component: Vec<u32>,
    /// The components of the last mask, in order of their first run.
    pub components: Vec<Component>,
    parent: Vec<u32>,
}

fn find(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        let p = parent[i as usize];
        parent[i as usize] = parent[p as usize];
        i = p;
    }
    i
}

impl Labeller {
    /// Labels `mask` (`width` px per row); the results are in the public fields.
    pub fn label(&mut self, mask: &[u8], width: usize) {
        self.runs.clear();
        self.parent.clear();
        self.run_component.clear();
        self.components.clear();
        if width == 0 {
            return;
        }
        let mut prev_start = 0usize; // first run of the previous row
        let mut prev_end = 0usize;
        for (y, row) in mask.chunks_exact(width).enumerate() {
            let row_start = self.runs.len();
            let mut x = 0;
            while x < width {
                if row[x] == 0 {
                    x += 1;
                    continue;
                }
                let x0 = x;
                while x < width && row[x] != 0 {
                    x += 1;
                }
                let id = self.runs.len() as u32;
                self.runs.push(Run {
                    y: y as u32,
                    x0: x0 as u32,
                    x1: x as u32,
                });
                self.parent.push(id);
                // 8-connected: a run of the row above touching [x0 - 1, x] joins.
                let mut p = prev_start;
                while p < prev_end {
                    let q = self.runs[p];
                    if q.x1 as usize + 1 > x0 && (q.x0 as usize) < x + 1 {
                        let a = find(&mut self.parent, id);
                        let b = find(&mut self.parent, p as u32);
                        if a != b {
                            let (lo, hi) = (a.min(b), a.max(b));
                            self.parent[hi as usize] = lo;
                        }
                    }
                    if q.x0 as usize > x {
                        break;
                    }
                    p += 1;
                }
            }
            prev_start = row_start;
            prev_end = self.runs.len();
        }
        // Roots come before their members (a union keeps the smaller index as root).
        let mut root_component = vec![u32::MAX; self.runs.len()];
        for i in 0..self.runs.len() {
            let root = find(&mut self.parent, i as u32) as usize;
            let r = self.runs[i];
            let c = if root_component[root] == u32::MAX {
                root_component[root] = self.components.len() as u32;
                self.components.push(Component {
                    area: 0,
                    x0: r.x0,
                    y0: r.y,
                    x1: r.x1,
                    y1: r.y + 1,
                });
                root_component[root]
            } else {
                root_component[root]
            };
            let comp = &mut self.components[c as usize];
            comp.area += r.x1 - r.x0;
            comp.x0 = comp.x0.min(r.x0);
            comp.x1 = comp.x1.max(r.x1);
            comp.y0 = comp.y0.min(r.y);
            comp.y1 = comp.y1.max(r.y + 1);
            self.run_component.push(c);
        }
    }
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

    #[test]
    fn components_are_counted_with_boxes() {
        let (m, w) = mask(&["##....#.", "##...#..", "......#.", "#.......", "###..###"]);
        let mut l = Labeller::default();
        l.label(&m, w);
        let mut got: Vec<_> = l
            .components
            .iter()
            .map(|c| (c.area, c.x0, c.y0, c.x1, c.y1))
            .collect();
        got.sort();
        assert_eq!(
            got,
            vec![
                (3, 5, 0, 7, 3),
                (3, 5, 4, 8, 5),
                (4, 0, 0, 2, 2),
                (4, 0, 3, 3, 5)
            ]
        );
        assert_eq!(l.run_component.len(), l.runs.len());
    }

    #[test]
    fn a_u_shape_is_one_component() {
        let (m, w) = mask(&["#...#", "#...#", "#####"]);
        let mut l = Labeller::default();
        l.label(&m, w);
        assert_eq!(l.components.len(), 1);
        assert_eq!(l.components[0].area, 9);
    }

    #[test]
    fn empty_masks() {
        let mut l = Labeller::default();
        l.label(&[], 0);
        l.label(&[0; 12], 4);
        assert!(l.components.is_empty());
    }
}
