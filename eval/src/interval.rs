//! Uncertainty of the reported figures: exact (Clopper–Pearson) intervals for success
//! rates and standard errors for means.

use serde::{Deserialize, Serialize};
use statrs::distribution::{Beta, ContinuousCDF};

/// A two-sided interval [lower, upper].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Interval {
    pub lower: f64,
    pub upper: f64,
}

/// The Clopper–Pearson interval at `confidence` (e.g. 0.95) for `successes` of `trials`.
///
/// Its ends are Beta quantiles: lower = B⁻¹(α/2; k, n − k + 1), upper =
/// B⁻¹(1 − α/2; k + 1, n − k), with 0 and 1 at the extremes.
///
/// ```
/// use ambient_eval::clopper_pearson;
/// let ci = clopper_pearson(0, 10, 0.95);
/// assert_eq!(ci.lower, 0.0);
/// assert!((ci.upper - 0.30849).abs() < 1e-5);
/// ```
pub fn clopper_pearson(successes: u64, trials: u64, confidence: f64) -> Interval {
    assert!(successes <= trials && trials > 0, "need 0 <= k <= n, n > 0");
    assert!(confidence > 0.0 && confidence < 1.0);
    let alpha = 1.0 - confidence;
    let (k, n) = (successes as f64, trials as f64);
    let lower = if successes == 0 {
        0.0
    } else {
        Beta::new(k, n - k + 1.0)
            .expect("positive shape parameters")
            .inverse_cdf(alpha / 2.0)
    };
    let upper = if successes == trials {
        1.0
    } else {
        Beta::new(k + 1.0, n - k)
            .expect("positive shape parameters")
            .inverse_cdf(1.0 - alpha / 2.0)
    };
    Interval { lower, upper }
}

/// A sample mean with its standard error (sample standard deviation / √n).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MeanSe {
    pub mean: f64,
    pub standard_error: f64,
    pub count: usize,
}

/// Mean and standard error of `values`; `None` when empty (the SE of one value is 0).
///
/// ```
/// use ambient_eval::mean_se;
/// let m = mean_se(&[1.0, 2.0, 3.0]).unwrap();
/// assert_eq!(m.mean, 2.0);
/// assert!((m.standard_error - (1.0f64 / 3.0).sqrt()).abs() < 1e-12);
/// ```
pub fn mean_se(values: &[f64]) -> Option<MeanSe> {
    if values.is_empty() {
        return None;
    }
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let standard_error = if values.len() > 1 {
        let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
        (var / n).sqrt()
    } else {
        0.0
    };
    Some(MeanSe {
        mean,
        standard_error,
        count: values.len(),
    })
}
