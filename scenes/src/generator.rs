//! The seeded grid-maze generator: a depth-first spanning tree over the cells plus a
//! few extra openings, so that several routes connect most start/goal pairs.

use rand::seq::SliceRandom;
use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::aabb::Aabb;
use crate::seed::derived_rng;

/// Parameters of a generated maze. Defaults are the paper's: a 5 m × 5 m maze of
/// 1 m cells, 0.1 m walls and 0.1 m obstacle padding.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MazeConfig {
    /// Seed of the spanning tree and of the extra openings.
    pub seed: u64,
    /// Cells along y.
    pub rows: usize,
    /// Cells along x.
    pub cols: usize,
    /// Side of one square cell (m).
    pub cell_size: f64,
    /// Wall thickness (m); walls are centred on the grid lines.
    pub wall_thickness: f64,
    /// Obstacle padding every planner respects (m), an L∞ inflation of the walls.
    pub padding: f64,
    /// Interior walls removed after the spanning tree, creating loops.
    pub extra_openings: usize,
}

impl Default for MazeConfig {
    fn default() -> Self {
        Self {
            seed: 0,
            rows: 5,
            cols: 5,
            cell_size: 1.0,
            wall_thickness: 0.1,
            padding: 0.1,
            extra_openings: 2,
        }
    }
}

impl MazeConfig {
    /// Distance from a grid line to the edge of the padded free space (m).
    pub fn margin(&self) -> f64 {
        0.5 * self.wall_thickness + self.padding
    }

    /// Checks the parameters, naming the first bad field.
    pub fn validate(&self) -> Result<(), (String, String, String)> {
        let bad = |f: &str, v: String, r: &str| Err((f.to_string(), v, r.to_string()));
        if self.rows < 2 || self.cols < 2 {
            return bad(
                "rows/cols",
                format!("{}x{}", self.rows, self.cols),
                "need at least 2 x 2 cells",
            );
        }
        if !(self.cell_size.is_finite() && self.cell_size > 0.0) {
            return bad("cell_size", self.cell_size.to_string(), "must be > 0");
        }
        if !(self.wall_thickness.is_finite() && self.wall_thickness > 0.0) {
            return bad(
                "wall_thickness",
                self.wall_thickness.to_string(),
                "must be > 0",
            );
        }
        if !(self.padding.is_finite() && self.padding >= 0.0) {
            return bad("padding", self.padding.to_string(), "must be >= 0");
        }
        if 2.0 * self.margin() >= self.cell_size {
            return bad(
                "padding",
                self.padding.to_string(),
                "walls plus padding leave no free space in a cell",
            );
        }
        Ok(())
    }
}

/// Which walls between neighbouring cells are open.
///
/// Cell `(i, j)` has column `i` (x) and row `j` (y).
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    pub rows: usize,
    pub cols: usize,
    /// `east[j * (cols - 1) + i]`: the wall between `(i, j)` and `(i + 1, j)` is open.
    pub east: Vec<bool>,
    /// `north[j * cols + i]`: the wall between `(i, j)` and `(i, j + 1)` is open.
    pub north: Vec<bool>,
}

impl Grid {
    /// True when the wall between `(i, j)` and `(i + 1, j)` is open.
    pub fn east_open(&self, i: usize, j: usize) -> bool {
        i + 1 < self.cols && self.east[j * (self.cols - 1) + i]
    }

    /// True when the wall between `(i, j)` and `(i, j + 1)` is open.
    pub fn north_open(&self, i: usize, j: usize) -> bool {
        j + 1 < self.rows && self.north[j * self.cols + i]
    }

    /// Generates the spanning tree and extra openings for `cfg`.
    pub fn generate(cfg: &MazeConfig) -> Self {
        let (rows, cols) = (cfg.rows, cfg.cols);
        let mut grid = Grid {
            rows,
            cols,
            east: vec![false; (cols - 1) * rows],
            north: vec![false; cols * (rows - 1)],
        };
        let mut rng = derived_rng(cfg.seed, &[0x6d617a65]);
        let mut visited = vec![false; rows * cols];
        let mut stack = vec![(0usize, 0usize)];
        visited[0] = true;
        while let Some(&(i, j)) = stack.last() {
            let mut next = Vec::with_capacity(4);
            if i > 0 && !visited[j * cols + i - 1] {
                next.push((i - 1, j));
            }
            if i + 1 < cols && !visited[j * cols + i + 1] {
                next.push((i + 1, j));
            }
            if j > 0 && !visited[(j - 1) * cols + i] {
                next.push((i, j - 1));
            }
            if j + 1 < rows && !visited[(j + 1) * cols + i] {
                next.push((i, j + 1));
            }
            if next.is_empty() {
                stack.pop();
                continue;
            }
            let (ni, nj) = next[rng.gen_range(0..next.len())];
            grid.open_between((i, j), (ni, nj));
            visited[nj * cols + ni] = true;
            stack.push((ni, nj));
        }
        let mut closed: Vec<(bool, usize)> = grid
            .east
            .iter()
            .enumerate()
            .filter(|(_, &o)| !o)
            .map(|(k, _)| (true, k))
            .chain(
                grid.north
                    .iter()
                    .enumerate()
                    .filter(|(_, &o)| !o)
                    .map(|(k, _)| (false, k)),
            )
            .collect();
        closed.shuffle(&mut rng);
        for &(is_east, k) in closed.iter().take(cfg.extra_openings) {
            if is_east {
                grid.east[k] = true;
            } else {
                grid.north[k] = true;
            }
        }
        grid
    }

    fn open_between(&mut self, a: (usize, usize), b: (usize, usize)) {
        let ((i0, j0), (i1, j1)) = if (a.1, a.0) < (b.1, b.0) {
            (a, b)
        } else {
            (b, a)
        };
        if j0 == j1 {
            debug_assert_eq!(i1, i0 + 1);
            self.east[j0 * (self.cols - 1) + i0] = true;
        } else {
            debug_assert_eq!(j1, j0 + 1);
            self.north[j0 * self.cols + i0] = true;
        }
    }

    /// The wall boxes: closed grid edges, merged into maximal straight runs, each
    /// extended by half a thickness past its end vertices so corners are solid.
    pub fn walls(&self, cfg: &MazeConfig) -> Vec<Aabb> {
        let c = cfg.cell_size;
        let h = 0.5 * cfg.wall_thickness;
        let mut walls = Vec::new();
        // Horizontal lines y = j * c, j = 0..=rows; segment i spans x in [i c, (i+1) c].
        for j in 0..=self.rows {
            let closed = |i: usize| j == 0 || j == self.rows || !self.north_open(i, j - 1);
            push_runs(self.cols, closed, |i0, i1| {
                walls.push(Aabb {
                    center: [(i0 + i1) as f64 * c / 2.0, j as f64 * c],
                    half_extents: [(i1 - i0) as f64 * c / 2.0 + h, h],
                })
            });
        }
        // Vertical lines x = i * c; segment j spans y in [j c, (j+1) c].
        for i in 0..=self.cols {
            let closed = |j: usize| i == 0 || i == self.cols || !self.east_open(i - 1, j);
            push_runs(self.rows, closed, |j0, j1| {
                walls.push(Aabb {
                    center: [i as f64 * c, (j0 + j1) as f64 * c / 2.0],
                    half_extents: [h, (j1 - j0) as f64 * c / 2.0 + h],
                })
            });
        }
        walls
    }
}

/// Calls `emit(start, end)` for each maximal run of consecutive closed segments
/// `start..end` among `0..n`.
fn push_runs(n: usize, closed: impl Fn(usize) -> bool, mut emit: impl FnMut(usize, usize)) {
    let mut k = 0;
    while k < n {
        if closed(k) {
            let start = k;
            while k < n && closed(k) {
                k += 1;
            }
            emit(start, k);
        } else {
            k += 1;
        }
    }
}
