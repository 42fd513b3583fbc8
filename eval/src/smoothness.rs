//! Smoothness (the paper's Eq. smoothness): the mean squared acceleration of the
//! not-a-knot cubic spline through a plan's waypoints.
//!
//! The waypoints sit at times t_k = k / (H − 1), a normalised duration T = 1 s, so plans
//! of different durations compare by shape alone. The spline's acceleration is
//! piecewise linear, so (1/T) ∫₀ᵀ ‖a(t)‖² dt is computed exactly: on an interval of
//! length h with end accelerations m₀, m₁ it is h (m₀² + m₀ m₁ + m₁²) / 3.
//!
//! For a fixed H the knot accelerations are a fixed linear map of the waypoints' second
//! differences; [`Smoothness::new`] solves the spline system for that map once, and each
//! plan then costs about H² multiply-adds per dimension.

use nalgebra::DMatrix;

/// The smoothness functional for plans of one horizon.
///
/// ```
/// use ambient_eval::Smoothness;
/// let s = Smoothness::new(5);
/// // x(t) = t² has a(t) = 2 everywhere, so the mean squared acceleration is 4.
/// let plan: Vec<f64> = (0..5).map(|k| (k as f64 / 4.0).powi(2)).collect();
/// assert!((s.of_plan(&plan, 1) - 4.0).abs() < 1e-12);
/// ```
#[derive(Debug, Clone)]
pub struct Smoothness {
    horizon: usize,
    /// m = solve · d: knot accelerations from the second differences d of the waypoints.
    solve: DMatrix<f64>,
}

impl Smoothness {
    /// The functional for `horizon` waypoints (H ≥ 2; H = 2 is a straight line).
    pub fn new(horizon: usize) -> Self {
        assert!(horizon >= 2, "a plan needs at least two waypoints");
        Self {
            horizon,
            solve: second_difference_to_acceleration(horizon),
        }
    }

    /// The horizon H this functional was built for.
    pub fn horizon(&self) -> usize {
        self.horizon
    }

    /// Mean squared acceleration (units²/s⁴ at T = 1 s) of a row-major `[H, dof]` plan,
    /// summed over its dimensions.
    pub fn of_plan<T: Copy + Into<f64>>(&self, plan: &[T], dof: usize) -> f64 {
        let n = self.horizon;
        assert_eq!(plan.len(), n * dof, "plan is not [H, dof]");
        if n == 2 {
            return 0.0;
        }
        let h = 1.0 / (n - 1) as f64;
        let y = |k: usize, d: usize| -> f64 { plan[k * dof + d].into() };
        // Second differences first: the cancellation happens once, in data units. One
        // column per dimension, so all dimensions' accelerations come from one
        // matrix product (nalgebra's blocked kernel, several times faster than a dot
        // product per knot and dimension).
        let diff = DMatrix::from_fn(n - 2, dof, |i, d| {
            (y(i + 2, d) - 2.0 * y(i + 1, d) + y(i, d)) / (h * h)
        });
        let m = &self.solve * diff;
        m.column_iter()
            .map(|m| {
                m.as_slice()
                    .windows(2)
                    .map(|w| h * (w[0] * w[0] + w[0] * w[1] + w[1] * w[1]) / 3.0)
                    .sum::<f64>()
            })
            .sum()
    }
}

/// Smoothness of trajectories of any length sampled at a fixed period, in real time:
/// the mean squared acceleration (units²/s⁴) over the trajectory's own duration.
///
/// Time-scaling a spline by T divides its acceleration by T², so this is
/// [`Smoothness::of_plan`] / T⁴ with T = (L − 1) dt; one [`Smoothness`] is built per
/// length met.
///
/// ```
/// use ambient_eval::TimedSmoothness;
/// let mut s = TimedSmoothness::default();
/// // x(t) = t² sampled every 0.5 s for 2 s: a(t) = 2, so the mean squared acceleration is 4.
/// let x: Vec<f64> = (0..5).map(|k| (0.5 * k as f64).powi(2)).collect();
/// assert!((s.of_trajectory(&x, 1, 0.5) - 4.0).abs() < 1e-9);
/// ```
#[derive(Debug, Clone, Default)]
pub struct TimedSmoothness {
    by_length: std::collections::HashMap<usize, Smoothness>,
}

impl TimedSmoothness {
    /// Mean squared acceleration of a row-major `[L, dof]` trajectory with samples `dt`
    /// seconds apart (0 for fewer than three samples: no acceleration is defined).
    pub fn of_trajectory<T: Copy + Into<f64>>(&mut self, traj: &[T], dof: usize, dt: f64) -> f64 {
        let len = traj.len() / dof;
        if len < 3 {
            return 0.0;
        }
        let duration = (len - 1) as f64 * dt;
        self.by_length
            .entry(len)
            .or_insert_with(|| Smoothness::new(len))
            .of_plan(traj, dof)
            / duration.powi(4)
    }
}

/// The `[H, H − 2]` matrix taking the waypoints' second differences
/// (y_{i+2} − 2 y_{i+1} + y_i) / h² to the not-a-knot spline's second derivatives at the
/// knots, for uniform knots on [0, 1].
///
/// As SciPy's `CubicSpline(bc_type="not-a-knot")`: for H = 3 the spline is the parabola
/// through the points (its second derivative is the one second difference).
fn second_difference_to_acceleration(horizon: usize) -> DMatrix<f64> {
    let n = horizon;
    if n == 2 {
        return DMatrix::zeros(2, 0);
    }
    if n == 3 {
        return DMatrix::from_element(3, 1, 1.0);
    }
    // A m = R d: first-derivative continuity at each interior knot i reads
    // (m_{i−1} + 4 m_i + m_{i+1}) / 6 = d_{i−1}, and a continuous third derivative at the
    // second and second-to-last knots (not-a-knot) m_0 − 2m_1 + m_2 = 0 (likewise at the end).
    let mut a = DMatrix::zeros(n, n);
    let mut r = DMatrix::zeros(n, n - 2);
    a[(0, 0)] = 1.0;
    a[(0, 1)] = -2.0;
    a[(0, 2)] = 1.0;
    a[(n - 1, n - 3)] = 1.0;
    a[(n - 1, n - 2)] = -2.0;
    a[(n - 1, n - 1)] = 1.0;
    for i in 1..n - 1 {
        a[(i, i - 1)] = 1.0 / 6.0;
        a[(i, i)] = 4.0 / 6.0;
        a[(i, i + 1)] = 1.0 / 6.0;
        r[(i, i - 1)] = 1.0;
    }
    a.lu()
        .solve(&r)
        .expect("the not-a-knot system is non-singular for H >= 4")
}
