//! Exact decomposition of a grid maze's padded free space into axis-aligned boxes.
//!
//! With walls centred on grid lines and L∞ padding, the padded free space is exactly
//! the union of: every cell's interior, every open wall's doorway, and the square
//! around each interior grid vertex that no wall touches. We cover it with
//! overlapping boxes (overlaps of positive area are what GCS needs to move between
//! regions): one box per maximal straight corridor — a run of ≥ 2 cells joined by
//! open walls along x or y — and one 2 × 2-cell box around each wall-free vertex.
//! Every cell has an open wall (the maze is connected), so every cell interior lies in
//! a corridor box.

use crate::aabb::Aabb;
use crate::generator::{Grid, MazeConfig};

/// The box over cells `i0..=i1` × `j0..=j1`, shrunk by the margin `m` on every side;
/// centre and half-extents are computed directly so scene files stay readable.
fn cell_span(c: f64, m: f64, (i0, i1): (usize, usize), (j0, j1): (usize, usize)) -> Aabb {
    Aabb {
        center: [
            (i0 + i1 + 1) as f64 * c / 2.0,
            (j0 + j1 + 1) as f64 * c / 2.0,
        ],
        half_extents: [
            (i1 + 1 - i0) as f64 * c / 2.0 - m,
            (j1 + 1 - j0) as f64 * c / 2.0 - m,
        ],
    }
}

/// The overlapping boxes whose union is exactly the padded free space of `grid`.
pub fn free_space_boxes(grid: &Grid, cfg: &MazeConfig) -> Vec<Aabb> {
    let c = cfg.cell_size;
    let m = cfg.margin();
    let mut boxes = Vec::new();
    // Corridors along x: cells i0..=i1 of row j joined by open east walls.
    for j in 0..grid.rows {
        let mut i = 0;
        while i < grid.cols {
            let i0 = i;
            while grid.east_open(i, j) {
                i += 1;
            }
            if i > i0 {
                boxes.push(cell_span(c, m, (i0, i), (j, j)));
            }
            i += 1;
        }
    }
    // Corridors along y.
    for i in 0..grid.cols {
        let mut j = 0;
        while j < grid.rows {
            let j0 = j;
            while grid.north_open(i, j) {
                j += 1;
            }
            if j > j0 {
                boxes.push(cell_span(c, m, (i, i), (j0, j)));
            }
            j += 1;
        }
    }
    // Interior vertices (i, j) with none of their four walls present.
    for j in 1..grid.rows {
        for i in 1..grid.cols {
            let free = grid.east_open(i - 1, j - 1)
                && grid.east_open(i - 1, j)
                && grid.north_open(i - 1, j - 1)
                && grid.north_open(i, j - 1);
            if free {
                boxes.push(cell_span(c, m, (i - 1, i), (j - 1, j)));
            }
        }
    }
    boxes
}
