//! Clamped uniform B-splines on `s ∈ [0, 1]`, the trajectory representation of Drake's
//! `KinematicTrajectoryOptimization` (`BsplineBasis(order, n, kClampedUniform, 0, 1)`):
//! the curve starts at the first control point, ends at the last, and lies in the
//! convex hull of its control points, and its derivative in the hull of the derivative's.

/// The basis: `order` (degree + 1) and `n` control points, knots clamped at 0 and 1
/// and uniform in between.
///
/// ```
/// use ambient_planners::trajopt::bspline::BsplineBasis;
/// let b = BsplineBasis::new(4, 10);
/// let (first, w) = b.evaluate(0.3);
/// assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12); // a partition of unity
/// assert!(first + w.len() <= 10);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct BsplineBasis {
    order: usize,
    n: usize,
    knots: Vec<f64>,
}

impl BsplineBasis {
    /// # Panics
    /// When `order < 2` or `n < order` (a construction bug, not user input: configs
    /// are validated before).
    pub fn new(order: usize, n: usize) -> Self {
        assert!(
            order >= 2 && n >= order,
            "B-spline of order {order} with {n} control points"
        );
        let interior = n - order; // interior knots
        let mut knots = vec![0.0; order];
        for i in 1..=interior {
            knots.push(i as f64 / (interior + 1) as f64);
        }
        knots.extend(std::iter::repeat_n(1.0, order));
        Self { order, n, knots }
    }

    pub fn order(&self) -> usize {
        self.order
    }

    /// Number of control points.
    pub fn len(&self) -> usize {
        self.n
    }

    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    pub fn knots(&self) -> &[f64] {
        &self.knots
    }

    /// The index of the first basis function that is non-zero at `s` (clamped to
    /// [0, 1]) and the `order` values from there (Cox–de Boor).
    pub fn evaluate(&self, s: f64) -> (usize, Vec<f64>) {
        let k = self.order;
        let s = s.clamp(0.0, 1.0);
        // The knot span [t_i, t_{i+1}) holding s; the last span also holds s = 1.
        let mut span = self.knots.partition_point(|&t| t <= s).saturating_sub(1);
        span = span.clamp(k - 1, self.n - 1);
        let t = &self.knots;
        let mut b = vec![0.0; k];
        b[0] = 1.0;
        let mut left = vec![0.0; k];
        let mut right = vec![0.0; k];
        for j in 1..k {
            left[j] = s - t[span + 1 - j];
            right[j] = t[span + j] - s;
            let mut saved = 0.0;
            for r in 0..j {
                let temp = b[r] / (right[r + 1] + left[j - r]);
                b[r] = saved + right[r + 1] * temp;
                saved = left[j - r] * temp;
            }
            b[j] = saved;
        }
        (span + 1 - k, b)
    }

    /// The basis of the derivative spline (one order lower, the inner knots) and the
    /// matrix taking control points to its control points: `d_i = D_i (c_{i+1} − c_i)`
    /// with `D_i = (order − 1) / (t_{i+order} − t_{i+1})`.
    pub fn derivative_weights(&self) -> Vec<f64> {
        let k = self.order;
        (0..self.n - 1)
            .map(|i| (k - 1) as f64 / (self.knots[i + k] - self.knots[i + 1]))
            .collect()
    }

    /// The derivative basis: order − 1, `n − 1` control points, knots without the
    /// first and last.
    pub fn derivative_basis(&self) -> BsplineBasis {
        BsplineBasis {
            order: self.order - 1,
            n: self.n - 1,
            knots: self.knots[1..self.knots.len() - 1].to_vec(),
        }
    }

    /// The `n × n` matrix `Q` with `∫₀¹ ‖ẋ(s)‖² ds = Σ_d cᵈᵀ Q cᵈ` over the coordinates
    /// `d` of the control points: exact (Gauss–Legendre with `order` nodes per knot
    /// span integrates the degree `2 (order − 2)` products exactly).
    pub fn energy_matrix(&self) -> Vec<Vec<f64>> {
        let n = self.n;
        let w = self.derivative_weights();
        let db = self.derivative_basis();
        // G_ab = ∫ N_a N_b over the derivative basis.
        let mut g = vec![vec![0.0; n - 1]; n - 1];
        let (nodes, weights) = gauss_legendre(self.order.max(2));
        for span in self.knots.windows(2) {
            let (a, b) = (span[0], span[1]);
            if b <= a {
                continue;
            }
            for (x, wq) in nodes.iter().zip(&weights) {
                let s = 0.5 * (a + b) + 0.5 * (b - a) * x;
                let (first, vals) = db.evaluate(s);
                for (i, vi) in vals.iter().enumerate() {
                    for (j, vj) in vals.iter().enumerate() {
                        g[first + i][first + j] += 0.5 * (b - a) * wq * vi * vj;
                    }
                }
            }
        }
        // ẋ = Σ_a N_a w_a (c_{a+1} − c_a): Q = Δᵀ diag(w) G diag(w) Δ.
        let mut q = vec![vec![0.0; n]; n];
        for a in 0..n - 1 {
            for b in 0..n - 1 {
                let v = w[a] * w[b] * g[a][b];
                if v == 0.0 {
                    continue;
                }
                q[a + 1][b + 1] += v;
                q[a][b] += v;
                q[a + 1][b] -= v;
                q[a][b + 1] -= v;
            }
        }
        q
    }

    /// Greville abscissae (the mean of each control point's `order − 1` inner knots):
    /// placing control point `i` at `f(ξ_i)` reproduces any linear `f` exactly.
    pub fn greville(&self) -> Vec<f64> {
        let k = self.order;
        (0..self.n)
            .map(|i| self.knots[i + 1..i + k].iter().sum::<f64>() / (k - 1) as f64)
            .collect()
    }
}

/// A B-spline curve in R^dof: a basis and `n` control points.
#[derive(Debug, Clone, PartialEq)]
pub struct Bspline {
    pub basis: BsplineBasis,
    /// `n` control points of `dof` coordinates each.
    pub control_points: Vec<Vec<f64>>,
}

impl Bspline {
    /// The point at `s ∈ [0, 1]`.
    pub fn value(&self, s: f64) -> Vec<f64> {
        let (first, w) = self.basis.evaluate(s);
        let dof = self.control_points[0].len();
        let mut out = vec![0.0; dof];
        for (i, wi) in w.iter().enumerate() {
            for (o, c) in out.iter_mut().zip(&self.control_points[first + i]) {
                *o += wi * c;
            }
        }
        out
    }

    /// The derivative's control points: by the convex hull property,
    /// `|ẋ_d(s)| ≤ max_i |d_i,d|` for every `s`.
    pub fn derivative_control_points(&self) -> Vec<Vec<f64>> {
        let w = self.basis.derivative_weights();
        self.control_points
            .windows(2)
            .zip(&w)
            .map(|(c, wi)| c[1].iter().zip(&c[0]).map(|(a, b)| wi * (a - b)).collect())
            .collect()
    }

    /// `∫₀¹ ‖ẋ(s)‖² ds`, exactly.
    pub fn energy(&self) -> f64 {
        let q = self.basis.energy_matrix();
        let dof = self.control_points[0].len();
        let mut e = 0.0;
        for (a, row) in q.iter().enumerate() {
            for (b, v) in row.iter().enumerate() {
                for d in 0..dof {
                    e += v * self.control_points[a][d] * self.control_points[b][d];
                }
            }
        }
        e
    }
}

/// Gauss–Legendre nodes and weights on [−1, 1] (Newton on the Legendre polynomial).
fn gauss_legendre(m: usize) -> (Vec<f64>, Vec<f64>) {
    let mut nodes = Vec::with_capacity(m);
    let mut weights = Vec::with_capacity(m);
    for i in 0..m {
        let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (m as f64 + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            // P_m(x) and its derivative by the three-term recurrence.
            let (mut p0, mut p1) = (1.0, x);
            for k in 2..=m {
                let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                p0 = p1;
                p1 = p2;
            }
            let p = if m == 0 {
                1.0
            } else if m == 1 {
                x
            } else {
                p1
            };
            let pm1 = if m == 1 { 1.0 } else { p0 };
            dp = m as f64 * (x * p - pm1) / (x * x - 1.0);
            let dx = p / dp;
            x -= dx;
            if dx.abs() < 1e-15 {
                break;
            }
        }
        nodes.push(x);
        weights.push(2.0 / ((1.0 - x * x) * dp * dp));
    }
    (nodes, weights)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_legendre_integrates_polynomials_exactly() {
        let (x, w) = gauss_legendre(4);
        // ∫ x^6 over [−1, 1] = 2/7 (degree 2m − 2 = 6 is exact).
        let v: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(6)).sum();
        assert!((v - 2.0 / 7.0).abs() < 1e-14, "{v}");
    }

    #[test]
    fn greville_points_reproduce_a_line_and_its_energy() {
        let b = BsplineBasis::new(4, 12);
        let (a, z) = ([0.0, 1.0], [3.0, -1.0]);
        let cps = b
            .greville()
            .iter()
            .map(|&s| vec![a[0] + s * (z[0] - a[0]), a[1] + s * (z[1] - a[1])])
            .collect();
        let sp = Bspline {
            basis: b,
            control_points: cps,
        };
        for k in 0..=20 {
            let s = k as f64 / 20.0;
            let v = sp.value(s);
            assert!((v[0] - 3.0 * s).abs() < 1e-12 && (v[1] - (1.0 - 2.0 * s)).abs() < 1e-12);
        }
        // Constant speed √13: energy 13.
        assert!((sp.energy() - 13.0).abs() < 1e-10, "{}", sp.energy());
    }
}
