//! The state space: a box in R^D with the Euclidean metric.

use rand::Rng;

/// A box-bounded real vector space, `lower <= q <= upper` per coordinate (metres for
/// the maze, radians for an arm).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoxSpace<const D: usize> {
    pub lower: [f64; D],
    pub upper: [f64; D],
}

impl<const D: usize> BoxSpace<D> {
    pub fn new(lower: [f64; D], upper: [f64; D]) -> Self {
        Self { lower, upper }
    }

    /// Euclidean distance between two states.
    #[inline]
    pub fn distance(&self, a: &[f64; D], b: &[f64; D]) -> f64 {
        distance(a, b)
    }

    /// The state a fraction `t` of the way from `a` to `b`.
    #[inline]
    pub fn interpolate(&self, a: &[f64; D], b: &[f64; D], t: f64) -> [f64; D] {
        std::array::from_fn(|i| a[i] + t * (b[i] - a[i]))
    }

    /// A uniformly random state in the box.
    #[inline]
    pub fn sample_uniform(&self, rng: &mut impl Rng) -> [f64; D] {
        std::array::from_fn(|i| rng.gen_range(self.lower[i]..=self.upper[i]))
    }

    /// True when `q` lies in the closed box.
    pub fn contains(&self, q: &[f64; D]) -> bool {
        (0..D).all(|i| q[i] >= self.lower[i] && q[i] <= self.upper[i])
    }

    /// Length of the box's diagonal, OMPL's "maximum extent".
    pub fn max_extent(&self) -> f64 {
        distance(&self.lower, &self.upper)
    }

    /// `range` if positive, else OMPL's default extension range: 0.2 × maximum extent.
    pub fn range_or_default(&self, range: f64) -> f64 {
        if range > 0.0 {
            range
        } else {
            0.2 * self.max_extent()
        }
    }
}

/// Euclidean distance in R^D.
#[inline]
pub fn distance<const D: usize>(a: &[f64; D], b: &[f64; D]) -> f64 {
    let mut s = 0.0;
    for i in 0..D {
        let d = a[i] - b[i];
        s += d * d;
    }
    s.sqrt()
}

/// Cumulative Euclidean arc length at each vertex of a polyline, starting at 0.
pub fn cumulative_lengths<S: AsRef<[f64]>>(states: &[S]) -> Vec<f64> {
    let mut cum = Vec::with_capacity(states.len());
    let mut total = 0.0;
    cum.push(0.0);
    for w in states.windows(2) {
        let (a, b) = (w[0].as_ref(), w[1].as_ref());
        let mut s = 0.0;
        for i in 0..a.len() {
            let d = a[i] - b[i];
            s += d * d;
        }
        total += f64::sqrt(s);
        cum.push(total);
    }
    cum
}

/// The segment of a polyline holding arc length `x` (from [`cumulative_lengths`],
/// at least two vertices) and the fraction of the way along it, in [0, 1].
pub fn segment_at(cum: &[f64], x: f64) -> (usize, f64) {
    // The last segment whose start lies at or before x.
    let k = cum
        .partition_point(|&c| c <= x)
        .saturating_sub(1)
        .min(cum.len() - 2);
    let len = cum[k + 1] - cum[k];
    let t = if len > 0.0 {
        ((x - cum[k]) / len).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (k, t)
}
