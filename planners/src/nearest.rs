//! Nearest-neighbour search over a growing tree of states.

use crate::space::distance;

/// Linear-scan nearest neighbour over a flat list of states.
///
/// For trees of a few thousand states a tight scan beats tree structures; the maze
/// RRT's trees stay well under that.
#[derive(Debug, Default, Clone)]
pub struct LinearNearest<const D: usize> {
    states: Vec<[f64; D]>,
}

impl<const D: usize> LinearNearest<D> {
    pub fn new() -> Self {
        Self { states: Vec::new() }
    }

    pub fn push(&mut self, q: [f64; D]) {
        self.states.push(q);
    }

    pub fn len(&self) -> usize {
        self.states.len()
    }

    pub fn is_empty(&self) -> bool {
        self.states.is_empty()
    }

    pub fn get(&self, i: usize) -> &[f64; D] {
        &self.states[i]
    }

    /// Index of the stored state nearest to `q` (first on ties); `None` when empty.
    pub fn nearest(&self, q: &[f64; D]) -> Option<usize> {
        let mut best = None;
        let mut best_d = f64::INFINITY;
        for (i, s) in self.states.iter().enumerate() {
            let mut d2 = 0.0;
            for k in 0..D {
                let d = s[k] - q[k];
                d2 += d * d;
            }
            if d2 < best_d {
                best_d = d2;
                best = Some(i);
            }
        }
        best
    }

    /// Distance from state `i` to `q`.
    pub fn distance_to(&self, i: usize, q: &[f64; D]) -> f64 {
        distance(&self.states[i], q)
    }
}
