//! Time parameterisation of geometric paths at per-axis velocity limits.

use crate::plan::Plan;

/// Times a piecewise-linear path so that each segment is traversed at the highest
/// constant speed whose every coordinate stays within `v_max[i]` (m/s or rad/s): a
/// segment with displacement Δ takes `max_i |Δ_i| / v_max[i]` seconds.
///
/// This is the time-optimal schedule for straight segments when velocity may change
/// instantly at waypoints, as for the paper's RRT data (1 m/s per axis).
///
/// ```
/// use ambient_planners::time_param::time_parameterize;
/// let plan = time_parameterize(&[[0.0, 0.0], [3.0, 1.0], [3.0, 3.0]], &[1.0, 1.0]);
/// assert_eq!(plan.times(), &[0.0, 3.0, 5.0]);
/// ```
pub fn time_parameterize<const D: usize>(states: &[[f64; D]], v_max: &[f64; D]) -> Plan {
    let times = fastest_times(states, v_max);
    let waypoints = states.iter().flat_map(|s| s.iter().copied()).collect();
    Plan::new(D, times, waypoints)
}

/// The waypoint times (s) of [`time_parameterize`] for states of any length (rows of
/// `v_max.len()` coordinates).
///
/// ```
/// use ambient_planners::time_param::fastest_times;
/// let t = fastest_times(&[vec![0.0, 0.0], vec![3.0, 1.0], vec![3.0, 3.0]], &[1.0, 1.0]);
/// assert_eq!(t, vec![0.0, 3.0, 5.0]);
/// ```
pub fn fastest_times<S: AsRef<[f64]>>(states: &[S], v_max: &[f64]) -> Vec<f64> {
    let mut times = Vec::with_capacity(states.len());
    let mut t = 0.0;
    if !states.is_empty() {
        times.push(t);
    }
    for w in states.windows(2) {
        let (a, b) = (w[0].as_ref(), w[1].as_ref());
        let dt = a
            .iter()
            .zip(b)
            .zip(v_max)
            .map(|((x, y), v)| (y - x).abs() / v)
            .fold(0.0, f64::max);
        t += dt;
        times.push(t);
    }
    times
}
