//! What the network predicts from what: a full plan from (start, goal), or — as the
//! paper's maze policy — a receding-horizon *action chunk* from the last few positions
//! and the goal, executed closed-loop.
//!
//! A chunk policy is trained on windows of the datasets' plans resampled at a fixed
//! control period `dt`: the condition is the positions at times k − obs_steps + 1 … k
//! and the goal. The chunk, as in Diffusion Policy, starts at the first observed time:
//! the positions at k − obs_steps + 1 … k − obs_steps + action_steps, so the U-Net
//! denoises the motion it continues, and sampling inpaints the observed part
//! ([`ChunkSpec::include_observed`]). Windows reaching past either end repeat the first
//! or the last position (the robot waits), as Diffusion Policy pads its sequences.

use rand::Rng;
use serde::{Deserialize, Serialize};
use tch::{Device, Tensor};

use crate::train::Normalizer;

/// The planner's input/output form.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Policy {
    /// All H waypoints of a plan at once, from the normalised (start, goal); open-loop.
    #[default]
    FullPlan,
    /// The next `action_steps` positions from the last `obs_steps` and the goal,
    /// re-planned every `execute_steps` (closed-loop).
    Chunk(ChunkSpec),
}

impl Policy {
    /// Size of the network's global condition for `dof` coordinates.
    pub fn cond_dim(&self, dof: usize) -> usize {
        match self {
            Policy::FullPlan => 2 * dof,
            Policy::Chunk(c) => (c.obs_steps + 1) * dof,
        }
    }
}

/// A chunk policy's timing; defaults are the paper's (2 observations, 16 actions at
/// 10 Hz, the first 8 executed).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ChunkSpec {
    /// Most recent positions the policy sees (≥ 1).
    pub obs_steps: usize,
    /// Positions per chunk (the U-Net's horizon), the observed ones included when
    /// `include_observed`.
    pub action_steps: usize,
    /// Positions executed before re-planning (1 … the chunk's future positions). Fewer
    /// means more network calls per rollout: rollout time grows as 1 / execute_steps.
    pub execute_steps: usize,
    /// The chunk's first `obs_steps` positions are the observed ones (Diffusion Policy's
    /// alignment), inpainted while sampling, so each chunk continues exactly from where
    /// the robot is and how it moved. Off: the chunk holds future positions only, and
    /// its first one is free to jump away from the last observed (measured on the maze,
    /// co-training α = 0.019, x₀-prediction: 4× the squared acceleration at hand-overs
    /// as inside a chunk, and rollouts 1.4× rougher overall; docs/notebook/maze-closed-loop-sweeps.md).
    /// Checkpoints written before this field existed were trained with it off.
    pub include_observed: bool,
    /// Control period, s.
    pub dt: f64,
    /// A rollout that has not reached the goal after this long fails, s.
    pub time_limit: f64,
    /// Time constant τ of the first-order low-pass filter between the sampled positions
    /// and the robot ([`LowPass`]), s; 0: positions are executed as sampled. The paper
    /// filters its actions this way before execution, which smooths the jump where one
    /// chunk hands over to the next at the cost of a lag of about τ behind the plan.
    /// Execution only: training ignores it, and an evaluation may override it.
    pub low_pass_time_constant: f64,
}

impl Default for ChunkSpec {
    fn default() -> Self {
        Self {
            obs_steps: 2,
            action_steps: 16,
            execute_steps: 8,
            include_observed: true,
            dt: 0.1,
            time_limit: 30.0,
            low_pass_time_constant: 0.0,
        }
    }
}

impl ChunkSpec {
    /// Why this spec is unusable, if it is.
    pub fn check(&self) -> Result<(), String> {
        if self.obs_steps == 0 || self.action_steps == 0 {
            return Err(format!(
                "policy: obs_steps = {} and action_steps = {} must be at least 1",
                self.obs_steps, self.action_steps
            ));
        }
        if self.include_observed && self.action_steps <= self.obs_steps {
            return Err(format!(
                "policy: action_steps = {} must exceed obs_steps = {} when the chunk \
                 includes the observed positions",
                self.action_steps, self.obs_steps
            ));
        }
        let future = self.action_steps - self.first_future();
        if self.execute_steps == 0 || self.execute_steps > future {
            return Err(format!(
                "policy: execute_steps = {} must lie in 1..={future}",
                self.execute_steps
            ));
        }
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(format!("policy: dt = {} s must be > 0", self.dt));
        }
        if !(self.time_limit.is_finite() && self.time_limit >= self.dt) {
            return Err(format!(
                "policy: time_limit = {} s must be at least dt",
                self.time_limit
            ));
        }
        let tau = self.low_pass_time_constant;
        if !(tau.is_finite() && tau >= 0.0) {
            return Err(format!(
                "policy: low_pass_time_constant = {tau} s must be finite and >= 0"
            ));
        }
        Ok(())
    }

    /// The filter between this policy's sampled positions and the robot.
    pub fn low_pass(&self) -> LowPass {
        LowPass::new(self.low_pass_time_constant, self.dt)
    }

    /// Index in a chunk of its first future position: `obs_steps` when the chunk
    /// includes the observed positions, else 0.
    pub fn first_future(&self) -> usize {
        if self.include_observed {
            self.obs_steps
        } else {
            0
        }
    }

    /// Control steps of the longest rollout.
    pub fn max_steps(&self) -> usize {
        (self.time_limit / self.dt).round() as usize
    }
}

/// A first-order low-pass filter at the control period: the robot's position moves
/// from `p` towards the commanded `u` as `p ← p + β (u − p)`, β = 1 − exp(−dt / τ), the
/// exact discretisation of τ ṗ = u − p with `u` held over each period. Between
/// consecutive filtered positions the robot moves in a straight line, so a rollout's
/// segments are still checked exactly.
///
/// ```
/// use ambient_nmp::policy::LowPass;
/// // A unit step through τ = 0.2 s at 10 Hz: after k periods, 1 − exp(−k dt / τ).
/// let filter = LowPass::new(0.2, 0.1);
/// let mut p = [0.0f32];
/// for k in 1..=5 {
///     filter.step(&mut p, &[1.0]);
///     let exact = 1.0 - (-(k as f64) * 0.1 / 0.2).exp();
///     assert!((p[0] as f64 - exact).abs() < 1e-6);
/// }
/// // τ = 0 executes the command as given.
/// LowPass::new(0.0, 0.1).step(&mut p, &[3.0]);
/// assert_eq!(p, [3.0]);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LowPass {
    beta: f64,
}

impl LowPass {
    /// The filter of time constant `time_constant` (s, ≥ 0) sampled every `dt` s.
    pub fn new(time_constant: f64, dt: f64) -> Self {
        let beta = if time_constant > 0.0 {
            1.0 - (-dt / time_constant).exp()
        } else {
            1.0
        };
        Self { beta }
    }

    /// Fraction of the remaining distance to the command covered in one period.
    pub fn beta(&self) -> f64 {
        self.beta
    }

    /// Moves `position` one period towards `command`.
    pub fn step(&self, position: &mut [f32], command: &[f32]) {
        for (p, &u) in position.iter_mut().zip(command) {
            *p = if self.beta == 1.0 {
                u
            } else {
                (*p as f64 + self.beta * (u as f64 - *p as f64)) as f32
            };
        }
    }
}

/// A plan of `H` waypoints equally spaced over `duration` s, resampled by linear
/// interpolation at `0, dt, 2 dt, …`; the last sample is the plan's last waypoint, at
/// the first multiple of `dt` not before `duration`. Returns row-major `[L, dof]`.
///
/// ```
/// use ambient_nmp::policy::resample;
/// // A 1-D plan 0 → 2 over 1 s, resampled at 0.25 s.
/// let r = resample(&[0.0, 1.0, 2.0], 1, 1.0, 0.25);
/// assert_eq!(r, vec![0.0, 0.5, 1.0, 1.5, 2.0]);
/// ```
pub fn resample(plan: &[f32], dof: usize, duration: f64, dt: f64) -> Vec<f32> {
    let h = plan.len() / dof;
    let last = &plan[(h - 1) * dof..];
    let samples = ((duration / dt) - 1e-9).ceil().max(0.0) as usize + 1;
    let mut out = Vec::with_capacity(samples * dof);
    for k in 0..samples {
        let s = (k as f64 * dt / duration.max(f64::MIN_POSITIVE)) * (h - 1) as f64;
        if k + 1 == samples || s >= (h - 1) as f64 {
            out.extend_from_slice(last);
            continue;
        }
        let i = s.floor() as usize;
        let f = (s - i as f64) as f32;
        for d in 0..dof {
            let (a, b) = (plan[i * dof + d], plan[(i + 1) * dof + d]);
            out.push(a + (b - a) * f);
        }
    }
    out
}

/// Rollouts of different lengths as one row-major `[len(paths), L, dof]` block, each
/// padded with its last position to the longest L; returns (block, lengths, L).
///
/// ```
/// use ambient_nmp::policy::pad_rollouts;
/// let (block, lengths, longest) = pad_rollouts(&[vec![0.0, 1.0], vec![5.0]], 1);
/// assert_eq!((block, lengths, longest), (vec![0.0, 1.0, 5.0, 5.0], vec![2, 1], 2));
/// ```
pub fn pad_rollouts(paths: &[Vec<f32>], dof: usize) -> (Vec<f32>, Vec<i64>, usize) {
    let lengths: Vec<i64> = paths.iter().map(|p| (p.len() / dof) as i64).collect();
    let longest = lengths.iter().copied().max().unwrap_or(0) as usize;
    let mut block = Vec::with_capacity(paths.len() * longest * dof);
    for p in paths {
        block.extend_from_slice(p);
        let last = &p[p.len() - dof..];
        (p.len() / dof..longest).for_each(|_| block.extend_from_slice(last));
    }
    (block, lengths, longest)
}

/// Every training trajectory of a chunk policy, padded and normalised in one tensor,
/// so a batch of windows is one `index_select`.
pub struct ChunkBank {
    spec: ChunkSpec,
    dof: usize,
    /// `[R, dof]`: each trajectory with `obs_steps − 1` copies of its start before and
    /// `action_steps` copies of its goal after it.
    rows: Tensor,
    /// Per dataset, per sample: (first padded row, samples L).
    spans: Vec<Vec<(i64, usize)>>,
}

impl ChunkBank {
    /// From per-dataset lists of resampled `[L, dof]` trajectories in data units.
    pub fn new(
        datasets: &[Vec<Vec<f32>>],
        dof: usize,
        spec: ChunkSpec,
        norm: &Normalizer,
        device: Device,
    ) -> Self {
        let (front, back) = (spec.obs_steps - 1, spec.action_steps);
        let mut rows: Vec<f32> = Vec::new();
        let mut spans = Vec::with_capacity(datasets.len());
        for trajectories in datasets {
            let mut ds_spans = Vec::with_capacity(trajectories.len());
            for tr in trajectories {
                let len = tr.len() / dof;
                ds_spans.push(((rows.len() / dof) as i64, len));
                let (first, last) = (&tr[..dof], &tr[(len - 1) * dof..]);
                (0..front).for_each(|_| rows.extend_from_slice(first));
                rows.extend_from_slice(tr);
                (0..back).for_each(|_| rows.extend_from_slice(last));
            }
            spans.push(ds_spans);
        }
        let d = dof as i64;
        let rows = norm.normalize(&Tensor::from_slice(&rows).reshape([-1, d]));
        Self {
            spec,
            dof,
            rows: rows.to_device(device),
            spans,
        }
    }

    /// A uniformly drawn window of each listed sample: returns (x₀ `[B, dof,
    /// action_steps]`, cond `[B, (obs_steps + 1) dof]`), both normalised.
    pub fn windows(&self, samples: &[(usize, usize)], rng: &mut impl Rng) -> (Tensor, Tensor) {
        // Observed rows of the window that precede the chunk.
        let lead = self.spec.obs_steps - self.spec.first_future();
        let width = (lead + self.spec.action_steps) as i64;
        let mut index = Vec::with_capacity(samples.len() * width as usize);
        let mut goal_index = Vec::with_capacity(samples.len());
        for &(d, i) in samples {
            let (row, len) = self.spans[d][i];
            // The window's current time k; k = L − 1 (already at the goal) teaches
            // nothing but waiting, so it is left out unless the plan is one sample.
            let k = rng.gen_range(0..len.saturating_sub(1).max(1)) as i64;
            index.extend((0..width).map(|j| row + k + j));
            // The goal is the trajectory's last sample, after the front padding.
            goal_index.push(row + (self.spec.obs_steps - 1 + len - 1) as i64);
        }
        let dev = self.rows.device();
        let b = samples.len() as i64;
        let (obs, d) = (self.spec.obs_steps as i64, self.dof as i64);
        let w = self
            .rows
            .index_select(0, &Tensor::from_slice(&index).to_device(dev))
            .reshape([b, width, d]);
        let goal = self
            .rows
            .index_select(0, &Tensor::from_slice(&goal_index).to_device(dev));
        let cond = Tensor::cat(&[w.narrow(1, 0, obs).reshape([b, obs * d]), goal], 1);
        let x0 = w
            .narrow(1, lead as i64, self.spec.action_steps as i64)
            .permute([0, 2, 1])
            .contiguous();
        (x0, cond)
    }
}
