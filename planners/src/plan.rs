//! A timed plan: `H` waypoints of `dof` coordinates with their times.

/// A trajectory sampled at `times` (s), waypoints row-major `[H, dof]` (m or rad),
/// linear between waypoints.
///
/// ```
/// use ambient_planners::plan::Plan;
/// let p = Plan::new(1, vec![0.0, 2.0], vec![0.0, 1.0]);
/// assert_eq!(p.value_at(1.0), vec![0.5]);
/// assert_eq!(p.duration(), 2.0);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    dof: usize,
    times: Vec<f64>,
    waypoints: Vec<f64>,
}

impl Plan {
    /// A plan from its times and row-major waypoints.
    ///
    /// # Panics
    /// When `waypoints.len() != times.len() * dof`, `times` is empty or decreasing —
    /// construction bugs, not user input.
    pub fn new(dof: usize, times: Vec<f64>, waypoints: Vec<f64>) -> Self {
        assert!(!times.is_empty() && waypoints.len() == times.len() * dof);
        assert!(
            times.windows(2).all(|w| w[1] >= w[0]),
            "times must not decrease"
        );
        Self {
            dof,
            times,
            waypoints,
        }
    }

    pub fn dof(&self) -> usize {
        self.dof
    }

    /// Number of waypoints.
    pub fn len(&self) -> usize {
        self.times.len()
    }

    pub fn is_empty(&self) -> bool {
        self.times.is_empty()
    }

    /// Waypoint times (s), starting at 0.
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    /// Row-major `[H, dof]` waypoints.
    pub fn waypoints(&self) -> &[f64] {
        &self.waypoints
    }

    /// Waypoint `k`.
    pub fn waypoint(&self, k: usize) -> &[f64] {
        &self.waypoints[k * self.dof..(k + 1) * self.dof]
    }

    /// Total duration (s).
    pub fn duration(&self) -> f64 {
        self.times[self.times.len() - 1] - self.times[0]
    }

    /// The linearly interpolated state at time `t` (s), clamped to the plan's span.
    pub fn value_at(&self, t: f64) -> Vec<f64> {
        let n = self.times.len();
        if t <= self.times[0] || n == 1 {
            return self.waypoint(0).to_vec();
        }
        if t >= self.times[n - 1] {
            return self.waypoint(n - 1).to_vec();
        }
        // First knot strictly after t.
        let k = self.times.partition_point(|&x| x <= t);
        let (t0, t1) = (self.times[k - 1], self.times[k]);
        let s = if t1 > t0 { (t - t0) / (t1 - t0) } else { 0.0 };
        let (a, b) = (self.waypoint(k - 1), self.waypoint(k));
        a.iter().zip(b).map(|(x, y)| x + s * (y - x)).collect()
    }

    /// The plan resampled at `h` times equally spaced over its span, first and last
    /// waypoints exactly preserved.
    pub fn resample_uniform(&self, h: usize) -> Plan {
        assert!(h >= 2, "need at least two waypoints");
        let (t0, t1) = (self.times[0], self.times[self.times.len() - 1]);
        let times: Vec<f64> = (0..h)
            .map(|k| t0 + (t1 - t0) * k as f64 / (h - 1) as f64)
            .collect();
        let mut waypoints = Vec::with_capacity(h * self.dof);
        for (k, &t) in times.iter().enumerate() {
            if k == h - 1 {
                waypoints.extend_from_slice(self.waypoint(self.len() - 1));
            } else {
                waypoints.extend(self.value_at(t));
            }
        }
        let times = times.iter().map(|t| t - t0).collect();
        Plan::new(self.dof, times, waypoints)
    }
}
