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

const NONE: u32 = u32::MAX;

/// An incremental k-d tree for nearest-neighbour queries in R^D.
///
/// Points are inserted in arrival order without rebalancing; RRT's samples arrive in
/// random order, which keeps the tree shallow. Queries cost O(log n) on average against
/// [`LinearNearest`]'s O(n).
#[derive(Debug, Default, Clone)]
pub struct KdTree<const D: usize> {
    points: Vec<[f64; D]>,
    children: Vec<[u32; 2]>,
}

impl<const D: usize> KdTree<D> {
    pub fn new() -> Self {
        Self {
            points: Vec::new(),
            children: Vec::new(),
        }
    }

    pub fn len(&self) -> usize {
        self.points.len()
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    pub fn get(&self, i: usize) -> &[f64; D] {
        &self.points[i]
    }

    /// Inserts `q`; its index is the previous [`KdTree::len`].
    pub fn push(&mut self, q: [f64; D]) {
        let id = self.points.len() as u32;
        self.points.push(q);
        self.children.push([NONE, NONE]);
        if id == 0 {
            return;
        }
        let (mut node, mut depth) = (0usize, 0usize);
        loop {
            let axis = depth % D;
            let side = (q[axis] >= self.points[node][axis]) as usize;
            let child = self.children[node][side];
            if child == NONE {
                self.children[node][side] = id;
                return;
            }
            node = child as usize;
            depth += 1;
        }
    }

    /// Index of the stored state nearest to `q` (lowest index on exact ties); `None`
    /// when empty.
    pub fn nearest(&self, q: &[f64; D]) -> Option<usize> {
        if self.points.is_empty() {
            return None;
        }
        let mut best = (f64::INFINITY, usize::MAX);
        self.search(0, 0, q, &mut best);
        Some(best.1)
    }

    /// Visits `node`'s subtree, near side first, skipping the far side when the
    /// splitting plane is farther than the best distance so far. (A tighter
    /// incremental-distance bound cost more than it pruned on RRT trees: 700 M vs
    /// 679 M instructions per 1,000 maze queries.)
    fn search(&self, node: u32, axis: usize, q: &[f64; D], best: &mut (f64, usize)) {
        let n = node as usize;
        let p = &self.points[n];
        let mut d2 = 0.0;
        for k in 0..D {
            let d = p[k] - q[k];
            d2 += d * d;
        }
        if d2 < best.0 || (d2 == best.0 && n < best.1) {
            *best = (d2, n);
        }
        let diff = q[axis] - p[axis];
        let [left, right] = self.children[n];
        let (near, far) = if diff >= 0.0 {
            (right, left)
        } else {
            (left, right)
        };
        let next = if axis + 1 == D { 0 } else { axis + 1 };
        if near != NONE {
            self.search(near, next, q, best);
        }
        if far != NONE && diff * diff <= best.0 {
            self.search(far, next, q, best);
        }
    }

    /// Distance from state `i` to `q`.
    pub fn distance_to(&self, i: usize, q: &[f64; D]) -> f64 {
        distance(&self.points[i], q)
    }
}

/// Largest dimension for which [`Nearest`] uses a [`KdTree`]. From
/// `ambient bench nearest`: the k-d tree is 0.8–33× the linear scan's speed in 2-D (faster
/// from ~1,000 points), but 0.2–0.6× in 7-D at the tree sizes RRT reaches (≤ 1,000).
pub const KD_TREE_MAX_DIM: usize = 3;

/// The planners' nearest-neighbour index: a [`KdTree`] up to [`KD_TREE_MAX_DIM`]
/// dimensions, a [`LinearNearest`] scan above. Both return the lowest index on ties,
/// so the choice never changes a planner's output.
#[derive(Debug, Clone)]
pub enum Nearest<const D: usize> {
    Kd(KdTree<D>),
    Linear(LinearNearest<D>),
}

impl<const D: usize> Default for Nearest<D> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const D: usize> Nearest<D> {
    pub fn new() -> Self {
        if D <= KD_TREE_MAX_DIM {
            Self::Kd(KdTree::new())
        } else {
            Self::Linear(LinearNearest::new())
        }
    }

    pub fn push(&mut self, q: [f64; D]) {
        match self {
            Self::Kd(t) => t.push(q),
            Self::Linear(t) => t.push(q),
        }
    }

    pub fn len(&self) -> usize {
        match self {
            Self::Kd(t) => t.len(),
            Self::Linear(t) => t.len(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn get(&self, i: usize) -> &[f64; D] {
        match self {
            Self::Kd(t) => t.get(i),
            Self::Linear(t) => t.get(i),
        }
    }

    /// Index of the stored state nearest to `q`; `None` when empty.
    #[inline]
    pub fn nearest(&self, q: &[f64; D]) -> Option<usize> {
        match self {
            Self::Kd(t) => t.nearest(q),
            Self::Linear(t) => t.nearest(q),
        }
    }

    /// Distance from state `i` to `q`.
    pub fn distance_to(&self, i: usize, q: &[f64; D]) -> f64 {
        distance(self.get(i), q)
    }
}
