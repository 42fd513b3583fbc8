//! Axis-aligned boxes in the plane and their closed-form point and segment queries.

use serde::{Deserialize, Serialize};

/// An axis-aligned box given by its centre and half-extents, in metres.
///
/// ```
/// use ambient_scenes::Aabb;
/// let b = Aabb::from_min_max([0.0, 0.0], [2.0, 1.0]);
/// assert_eq!(b.signed_distance([3.0, 0.5]), 1.0);
/// assert_eq!(b.signed_distance([1.0, 0.5]), -0.5);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Aabb {
    /// Centre of the box (m).
    pub center: [f64; 2],
    /// Half the side lengths along x and y (m); both positive.
    pub half_extents: [f64; 2],
}

impl Aabb {
    /// The box spanning `min` to `max` (m).
    pub fn from_min_max(min: [f64; 2], max: [f64; 2]) -> Self {
        Self {
            center: [(min[0] + max[0]) * 0.5, (min[1] + max[1]) * 0.5],
            half_extents: [(max[0] - min[0]) * 0.5, (max[1] - min[1]) * 0.5],
        }
    }

    /// Lower corner (m).
    pub fn min(&self) -> [f64; 2] {
        [
            self.center[0] - self.half_extents[0],
            self.center[1] - self.half_extents[1],
        ]
    }

    /// Upper corner (m).
    pub fn max(&self) -> [f64; 2] {
        [
            self.center[0] + self.half_extents[0],
            self.center[1] + self.half_extents[1],
        ]
    }

    /// The box grown by `r` metres along each axis (the L∞ Minkowski sum with a square).
    pub fn inflated(&self, r: f64) -> Self {
        Self {
            center: self.center,
            half_extents: [self.half_extents[0] + r, self.half_extents[1] + r],
        }
    }

    /// True when `p` lies strictly inside the box (the boundary is outside).
    #[inline]
    pub fn contains_interior(&self, p: [f64; 2]) -> bool {
        (p[0] - self.center[0]).abs() < self.half_extents[0]
            && (p[1] - self.center[1]).abs() < self.half_extents[1]
    }

    /// True when `p` lies in the closed box.
    #[inline]
    pub fn contains_closed(&self, p: [f64; 2]) -> bool {
        (p[0] - self.center[0]).abs() <= self.half_extents[0]
            && (p[1] - self.center[1]).abs() <= self.half_extents[1]
    }

    /// Euclidean signed distance (m): positive outside, minus the depth to the nearest
    /// face inside.
    #[inline]
    pub fn signed_distance(&self, p: [f64; 2]) -> f64 {
        let dx = (p[0] - self.center[0]).abs() - self.half_extents[0];
        let dy = (p[1] - self.center[1]).abs() - self.half_extents[1];
        let ox = dx.max(0.0);
        let oy = dy.max(0.0);
        (ox * ox + oy * oy).sqrt() + dx.max(dy).min(0.0)
    }

    /// True when the closed segment `a`–`b` meets the open interior of the box.
    ///
    /// Exact (a slab test, no sampling): a segment that only touches the boundary is
    /// reported free.
    #[inline]
    pub fn segment_hits_interior(&self, a: [f64; 2], b: [f64; 2]) -> bool {
        // Cheap reject: the segment's bounding box misses the box.
        for i in 0..2 {
            let (lo, hi) = (
                self.center[i] - self.half_extents[i],
                self.center[i] + self.half_extents[i],
            );
            if a[i].max(b[i]) <= lo || a[i].min(b[i]) >= hi {
                return false;
            }
        }
        let mut t_enter = f64::NEG_INFINITY;
        let mut t_exit = f64::INFINITY;
        for i in 0..2 {
            let lo = self.center[i] - self.half_extents[i];
            let hi = self.center[i] + self.half_extents[i];
            let d = b[i] - a[i];
            if d == 0.0 {
                if a[i] <= lo || a[i] >= hi {
                    return false;
                }
            } else {
                let t1 = (lo - a[i]) / d;
                let t2 = (hi - a[i]) / d;
                let (t_lo, t_hi) = if t1 < t2 { (t1, t2) } else { (t2, t1) };
                t_enter = t_enter.max(t_lo);
                t_exit = t_exit.min(t_hi);
            }
        }
        t_enter < t_exit && t_enter < 1.0 && t_exit > 0.0
    }

    /// The largest penetration depth (m) of any point of the closed segment `a`–`b`:
    /// 0 when the segment stays outside the open interior.
    ///
    /// Exact: inside the box the depth is the minimum of four affine functions of the
    /// segment parameter, a concave function whose maximum lies at an end or where two
    /// of them cross, so only those few parameters are evaluated.
    ///
    /// ```
    /// use ambient_scenes::Aabb;
    /// let b = Aabb::from_min_max([0.0, 0.0], [2.0, 1.0]);
    /// assert_eq!(b.segment_max_depth([-1.0, 0.5], [3.0, 0.5]), 0.5);
    /// assert_eq!(b.segment_max_depth([-1.0, 2.0], [3.0, 2.0]), 0.0);
    /// ```
    pub fn segment_max_depth(&self, a: [f64; 2], b: [f64; 2]) -> f64 {
        let (lo, hi) = (self.min(), self.max());
        let d = [b[0] - a[0], b[1] - a[1]];
        // depth(s) = min_k (c_k + m_k s): distances to the four faces along the segment.
        let lines = [
            (a[0] - lo[0], d[0]),
            (hi[0] - a[0], -d[0]),
            (a[1] - lo[1], d[1]),
            (hi[1] - a[1], -d[1]),
        ];
        let depth = |s: f64| {
            lines
                .iter()
                .map(|&(c, m)| c + m * s)
                .fold(f64::INFINITY, f64::min)
        };
        let mut best = depth(0.0).max(depth(1.0));
        for i in 0..4 {
            for j in i + 1..4 {
                let (ci, mi) = lines[i];
                let (cj, mj) = lines[j];
                if mi != mj {
                    let s = (cj - ci) / (mi - mj);
                    if (0.0..=1.0).contains(&s) {
                        best = best.max(depth(s));
                    }
                }
            }
        }
        best.max(0.0)
    }

    /// Area (m²).
    pub fn area(&self) -> f64 {
        4.0 * self.half_extents[0] * self.half_extents[1]
    }
}
