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
    let mut times = Vec::with_capacity(states.len());
    let mut t = 0.0;
    times.push(t);
    for w in states.windows(2) {
        let dt = (0..D)
            .map(|i| (w[1][i] - w[0][i]).abs() / v_max[i])
            .fold(0.0, f64::max);
        t += dt;
        times.push(t);
    }
    let waypoints = states.iter().flat_map(|s| s.iter().copied()).collect();
    Plan::new(D, times, waypoints)
}
