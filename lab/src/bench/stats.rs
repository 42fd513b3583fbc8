//! The order statistics the benchmarks report.

use std::time::Instant;

/// The `p`-quantile of `v` by rounding `(n − 1)·p` to the nearest rank (sorts `v`);
/// NaN for an empty `v`.
///
/// ```
/// let mut v = vec![3.0, 1.0, 2.0];
/// assert_eq!(ambient_lab::bench::stats::percentile(&mut v, 0.5), 2.0);
/// ```
pub fn percentile(v: &mut [f64], p: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() as f64 - 1.0) * p).round() as usize]
}

/// The median of `v`, interpolated between the middle two for an even count (sorts
/// `v`); NaN for an empty `v`.
///
/// ```
/// let mut v = vec![4.0, 1.0, 2.0, 3.0];
/// assert_eq!(ambient_lab::bench::stats::median(&mut v), 2.5);
/// ```
pub fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// The median wall time (s) of `repeats` calls of `f`, after one untimed warm-up call.
pub fn median_time(repeats: usize, mut f: impl FnMut()) -> f64 {
    f();
    let mut t: Vec<f64> = (0..repeats)
        .map(|_| {
            let t0 = Instant::now();
            f();
            t0.elapsed().as_secs_f64()
        })
        .collect();
    percentile(&mut t, 0.5)
}
