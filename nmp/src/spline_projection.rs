//! Sampled plans projected onto a clamped cubic B-spline: the least-squares smooth plan
//! with the same ends.
//!
//! A full plan's waypoints `x_0 … x_{H−1}` are read as samples of a curve at
//! `s_i = i / (H − 1)` and replaced by the clamped uniform cubic B-spline with `K`
//! control points closest to them in the least-squares sense, its first and last
//! control points pinned to `x_0` and `x_{H−1}` (so the ends, start and goal under
//! inpainting, are kept exactly). It is a linear map `P` (H × H), the same for every
//! plan and joint, applied after sampling; training never sees it. With
//! [`SplineProjection::waypoints`] set, the fitted spline is read out at that many
//! equally spaced times instead (`P` is then `waypoints × H`): how a student that
//! samples a short plan (`ambient distill --student-horizon`) returns plans of its
//! teacher's length.
//!
//! Why: the sampled plans' roughness is the waypoint noise the last denoising call
//! leaves (about 0.01 rad per waypoint on the arm; docs/notebook/low-noise-end.md), a
//! signal at the highest frequencies the horizon holds, while the plan itself — the arm's
//! D_p is optimised as a 12-control-point cubic B-spline — lives at the lowest.
//! `K` sets the cut: fewer control points remove more (and round corners more); the
//! cost is one H × H matrix product per plan.
//!
//! ```
//! use ambient_nmp::spline_projection::SplineProjection;
//! let p = SplineProjection::new(8);
//! let m = p.matrix(32).unwrap();
//! // Ends are kept, and a straight line (any affine plan) is reproduced exactly.
//! let line: Vec<f64> = (0..32).map(|i| 2.0 - 0.1 * i as f64).collect();
//! let out: Vec<f64> = (0..32).map(|r| (0..32).map(|c| m[r * 32 + c] * line[c]).sum()).collect();
//! assert!(out.iter().zip(&line).all(|(a, b)| (a - b).abs() < 1e-9));
//! ```

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};
use tch::Tensor;

use ambient_planners::trajopt::bspline::BsplineBasis;

/// Order (degree + 1) of the B-spline plans are projected onto: cubic, so the plan's
/// acceleration is continuous, as the smoothness metric's cubic spline assumes.
const ORDER: usize = 4;

/// The projection's one setting.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SplineProjection {
    /// Control points `K` of the cubic B-spline (4 ≤ K ≤ H). Fewer: smoother plans that
    /// follow the sampled path less closely (every K measured on the shipped planners in
    /// docs/notebook/spline-projection.md).
    pub control_points: usize,
    /// Waypoints of the returned plan: the fitted spline evaluated at this many equally
    /// spaced times from start to goal (≥ 2). Absent (the default, and not written):
    /// as many as were sampled. Reading out more points than were sampled costs only
    /// the larger product; the network's cost is set by the sampled horizon.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub waypoints: Option<usize>,
}

impl SplineProjection {
    /// A projection onto `control_points` control points, returning as many waypoints
    /// as were sampled.
    pub fn new(control_points: usize) -> Self {
        Self {
            control_points,
            waypoints: None,
        }
    }

    /// Why this projection cannot be built for plans of `horizon` waypoints, if it cannot
    /// (`control_points = K: …`; callers put their field's path in front).
    pub fn check(&self, horizon: usize) -> Result<(), String> {
        let k = self.control_points;
        if let Some(w) = self.waypoints.filter(|&w| w < 2) {
            return Err(format!(
                "waypoints = {w}: a plan needs at least 2 (its start and goal)"
            ));
        }
        if k < ORDER {
            return Err(format!(
                "control_points = {k}: a cubic B-spline needs at least {ORDER}"
            ));
        }
        if k > horizon {
            return Err(format!(
                "control_points = {k}: more than the plan's {horizon} waypoints"
            ));
        }
        Ok(())
    }

    /// Waypoints of the plans this projection returns from plans of `horizon`.
    pub fn output_waypoints(&self, horizon: usize) -> usize {
        self.waypoints.unwrap_or(horizon)
    }

    /// The projection `P`, row-major `[W, H]` (W: [`SplineProjection::output_waypoints`]):
    /// plan ↦ `P · plan` for each joint.
    pub fn matrix(&self, horizon: usize) -> Result<Vec<f64>, String> {
        self.check(horizon)?;
        let (h, k, w) = (horizon, self.control_points, self.output_waypoints(horizon));
        let basis = BsplineBasis::new(ORDER, k);
        // Row i: the basis functions at s_i = i / (n − 1); n ≥ 2 (checked).
        let at = |n: usize| {
            let mut b = DMatrix::<f64>::zeros(n, k);
            for i in 0..n {
                let (first, v) = basis.evaluate(i as f64 / (n - 1) as f64);
                for (j, v) in v.into_iter().enumerate() {
                    b[(i, first + j)] = v;
                }
            }
            b
        };
        let (b, out) = (at(h), at(w));
        // Ends pinned: c_0 = x_0, c_{K−1} = x_{H−1} (a clamped spline passes through
        // both), so `E x` is their contribution at the sampled times and the K − 2
        // interior control points fit the rest: c_in = (B_inᵀ B_in)⁻¹ B_inᵀ (I − E) x.
        // Read out at the output times: P = E_out + B_out,in c_in.
        let ends = |b: &DMatrix<f64>| {
            let mut e = DMatrix::<f64>::zeros(b.nrows(), h);
            e.set_column(0, &b.column(0));
            e.set_column(h - 1, &b.column(k - 1));
            e
        };
        let inner = b.columns(1, k - 2).into_owned();
        let normal = inner.transpose() * &inner;
        let solve = normal.cholesky().ok_or_else(|| {
            format!("control_points = {k}: too many for {h} waypoints (singular fit)")
        })?;
        let fit = solve.solve(&inner.transpose());
        // Associated so that no H × H × H product is formed: (K − 2) × H × H, then
        // W × (K − 2) × H.
        let p = ends(&out)
            + out.columns(1, k - 2) * (fit * (DMatrix::<f64>::identity(h, h) - ends(&b)));
        Ok((0..w)
            .flat_map(|r| (0..h).map(move |c| (r, c)))
            .map(|(r, c)| p[(r, c)])
            .collect())
    }

    /// Projects plans `[..., H, dof]` (any float tensor, any device) along `H`, giving
    /// `[..., W, dof]`.
    pub fn apply(&self, plans: &Tensor) -> Result<Tensor, String> {
        let size = plans.size();
        let Some(&h) = size.len().checked_sub(2).map(|i| &size[i]) else {
            return Err(format!("plans of shape {size:?}: expected [..., H, dof]"));
        };
        let h = h as usize;
        let w = self.output_waypoints(h) as i64;
        let p = Tensor::from_slice(&self.matrix(h)?)
            .reshape([w, h as i64])
            .to_kind(plans.kind())
            .to_device(plans.device());
        Ok(p.matmul(plans))
    }
}

/// `P · plan` for one row-major plan `[H, dof]` in f64 (the reference the tests use);
/// `p` is row-major `[W, H]`, the result `[W, dof]`.
pub fn project_plan(p: &[f64], plan: &[f64], dof: usize) -> Vec<f64> {
    let h = plan.len() / dof;
    let w = p.len() / h;
    let mut out = vec![0.0; w * dof];
    for r in 0..w {
        for c in 0..h {
            let w = p[r * h + c];
            if w != 0.0 {
                for j in 0..dof {
                    out[r * dof + j] += w * plan[c * dof + j];
                }
            }
        }
    }
    out
}
