//! Planning with a trained run: full plans sampled for queries, and chunk policies
//! rolled out closed-loop, with the EMA weights (the policy half of a run, as Diffusion
//! Policy separates its policy from the workspace that trains it).

use tch::{Device, Kind, Tensor};

use super::{TrainError, Trainer};
use crate::diffusion::{Known, Sampler};
use crate::policy::Policy;
use crate::spline_projection::SplineProjection;

/// Which of a run's two sets of weights [`Trainer::sample_conditioned`] uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Weights {
    /// The exponential moving average, without gradients: what planning uses.
    Ema,
    /// The weights the optimiser moves, differentiably.
    Training,
}

impl Trainer {
    /// Rolls a chunk policy out closed-loop, `n` times per query, with the EMA weights:
    /// from each start, sample a chunk from the last `obs_steps` positions and the goal
    /// (its observed part inpainted when it includes it), move through its first
    /// `execute_steps` future positions (through the spec's
    /// [`LowPass`](crate::policy::LowPass) filter, if any), repeat; a rollout ends at the
    /// first position within `goal_tolerance` (m) of its goal or at the time limit.
    /// `starts`/`goals` are `[Q, dof]` in data units; returns `Q n` trajectories
    /// (query-major), each row-major `[L, dof]` at the policy's `dt`, starting at the
    /// start. Errors for a full-plan checkpoint.
    pub fn rollout(
        &self,
        starts: &[f32],
        goals: &[f32],
        n: usize,
        seed: u64,
        goal_tolerance: f64,
    ) -> Result<Vec<Vec<f32>>, TrainError> {
        let Policy::Chunk(spec) = self.config.policy else {
            return Err(TrainError::Data(
                "a full-plan planner has no closed-loop rollout; use `sample`".into(),
            ));
        };
        let (dof, d) = (self.dof, self.dof as i64);
        let total = self.check_queries(starts, goals, n)? * n;
        let goal = |i: usize| &goals[i / n * dof..(i / n + 1) * dof];
        let reached = |p: &[f32], g: &[f32]| {
            let d2: f64 = p.iter().zip(g).map(|(a, b)| ((a - b) as f64).powi(2)).sum();
            d2.sqrt() <= goal_tolerance
        };
        let mut paths: Vec<Vec<f32>> = (0..total)
            .map(|i| starts[i / n * dof..(i / n + 1) * dof].to_vec())
            .collect();
        let mut active: Vec<usize> = (0..total)
            .filter(|&i| !reached(&paths[i], goal(i)))
            .collect();
        let (obs_steps, actions, first) = (spec.obs_steps, spec.action_steps, spec.first_future());
        let filter = spec.low_pass();
        tch::manual_seed(seed as i64);
        let mut elapsed = 0;
        while !active.is_empty() && elapsed < spec.max_steps() {
            let b = active.len() as i64;
            let mut obs = Vec::with_capacity(active.len() * obs_steps * dof);
            let mut goal_rows = Vec::with_capacity(active.len() * dof);
            for &i in &active {
                let len = paths[i].len() / dof;
                for j in 0..obs_steps {
                    let k = (len + j).saturating_sub(obs_steps);
                    obs.extend_from_slice(&paths[i][k * dof..(k + 1) * dof]);
                }
                goal_rows.extend_from_slice(goal(i));
            }
            let norm = |v: &[f32], rows: i64| {
                self.normalizer
                    .normalize(&Tensor::from_slice(v).reshape([b, rows, d]))
                    .reshape([b, rows * d])
            };
            let cond = Tensor::cat(&[norm(&obs, obs_steps as i64), norm(&goal_rows, 1)], 1)
                .to_device(self.device);
            let x_t = crate::noise::randn(&[b, d, actions as i64], Kind::Float, self.device);
            let x0 = self.sample_conditioned(&cond, x_t, self.config.sampler, Weights::Ema);
            let chunk = Vec::<f32>::try_from(
                self.normalizer
                    .denormalize(&x0.permute([0, 2, 1]))
                    .to_device(Device::Cpu)
                    .contiguous()
                    .flatten(0, -1),
            )?;
            let execute = spec.execute_steps.min(spec.max_steps() - elapsed);
            let mut still = Vec::with_capacity(active.len());
            for (row, &i) in active.iter().enumerate() {
                let mut done = false;
                let mut position = paths[i][paths[i].len() - dof..].to_vec();
                for a in first..first + execute {
                    let command = &chunk[(row * actions + a) * dof..(row * actions + a + 1) * dof];
                    filter.step(&mut position, command);
                    paths[i].extend_from_slice(&position);
                    if reached(&position, goal(i)) {
                        done = true;
                        break;
                    }
                }
                if !done {
                    still.push(i);
                }
            }
            active = still;
            elapsed += execute;
        }
        Ok(paths)
    }

    /// Projects the plans [`Trainer::sample`] returns onto a cubic B-spline of
    /// `control_points` control points ([`SplineProjection`]), or not at all for 0: the
    /// override `ambient eval --spline-control-points` and the Python planner apply.
    /// A planner that resamples its plans ([`SplineProjection::waypoints`]) keeps doing
    /// so. Errors for a chunk policy (its executed positions take the low-pass filter),
    /// for more control points than the horizon holds, and for 0 on a planner that
    /// resamples (its plans would come back at the sampled length).
    pub fn set_spline_projection(&mut self, control_points: usize) -> Result<(), TrainError> {
        let waypoints = self
            .config
            .spline_projection
            .and_then(|p| p.waypoints)
            .filter(|&w| w != self.horizon);
        if control_points == 0 {
            if let Some(w) = waypoints {
                return Err(TrainError::Data(format!(
                    "spline_projection.control_points = 0: this planner samples {} waypoints \
                     and returns {w} through its projection, which cannot be turned off",
                    self.horizon
                )));
            }
            self.config.spline_projection = None;
            return Ok(());
        }
        if matches!(self.config.policy, Policy::Chunk(_)) {
            return Err(TrainError::Data(format!(
                "spline_projection.control_points = {control_points}: projects full plans, but \
                 this planner is a chunk policy (its executed positions take the low-pass filter)"
            )));
        }
        let projection = SplineProjection {
            control_points,
            waypoints,
        };
        projection
            .check(self.horizon)
            .map_err(|e| TrainError::Data(format!("spline_projection.{e}")))?;
        self.config.spline_projection = Some(projection);
        Ok(())
    }

    /// Waypoints of each plan [`Trainer::sample`] returns: the network's horizon, or
    /// what the spline projection reads out ([`SplineProjection::waypoints`]).
    pub fn plan_horizon(&self) -> usize {
        match &self.config.spline_projection {
            Some(p) => p.output_waypoints(self.horizon),
            None => self.horizon,
        }
    }

    /// Checks the queries given to [`Trainer::sample`] and [`Trainer::rollout`]:
    /// `starts` and `goals` the same length, a whole number (≥ 1) of queries of the
    /// planner's dof, every value finite, and `n ≥ 1` plans each. Returns the number
    /// of queries.
    pub fn check_queries(
        &self,
        starts: &[f32],
        goals: &[f32],
        n: usize,
    ) -> Result<usize, TrainError> {
        let bad = |m: String| Err(TrainError::Data(m));
        if n == 0 {
            return bad("n = 0: sample at least one plan per query".into());
        }
        if starts.len() != goals.len() {
            return bad(format!(
                "{} start values but {} goal values",
                starts.len(),
                goals.len()
            ));
        }
        if starts.is_empty() || !starts.len().is_multiple_of(self.dof) {
            return bad(format!(
                "{} start values: not a whole number (>= 1) of queries of the planner's dof {}",
                starts.len(),
                self.dof
            ));
        }
        for (name, v) in [("start", starts), ("goal", goals)] {
            if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                return bad(format!(
                    "query {} {name}[{}] = {}: not finite",
                    i / self.dof,
                    i % self.dof,
                    v[i]
                ));
            }
        }
        Ok(starts.len() / self.dof)
    }

    /// Samples `n` plans per query with the EMA weights: `starts`/`goals` are `[Q, dof]`
    /// in data units; returns `[Q, n, W, dof]` in data units (W:
    /// [`Trainer::plan_horizon`]), each plan projected onto a B-spline when the config's
    /// `spline_projection` asks for it. For full-plan policies
    /// (a chunk policy's plans come from [`Trainer::rollout`]). Bad queries are an
    /// error ([`Trainer::check_queries`]).
    pub fn sample(
        &self,
        starts: &[f32],
        goals: &[f32],
        n: usize,
        seed: u64,
    ) -> Result<Tensor, TrainError> {
        let d = self.dof as i64;
        let q = self.check_queries(starts, goals, n)? as i64;
        let norm = |v: &[f32]| {
            self.normalizer
                .normalize(&Tensor::from_slice(v).reshape([q, d]))
        };
        let rep = |t: Tensor| {
            t.to_device(self.device)
                .repeat_interleave_self_int(n as i64, 0, None)
        };
        let (first, last) = (rep(norm(starts)), rep(norm(goals)));
        let cond = Tensor::cat(&[&first, &last], 1);
        tch::manual_seed(seed as i64);
        let x_t = crate::noise::randn(
            &[q * n as i64, d, self.horizon as i64],
            Kind::Float,
            self.device,
        );
        let x0 = self.sample_conditioned(&cond, x_t, self.config.sampler, Weights::Ema);
        let mut plans = self.normalizer.denormalize(&x0.permute([0, 2, 1]));
        if let Some(projection) = &self.config.spline_projection {
            plans = projection
                .apply(&plans)
                .map_err(|e| TrainError::Data(format!("spline_projection.{e}")))?;
        }
        Ok(plans
            .reshape([q, n as i64, self.plan_horizon() as i64, d])
            .contiguous())
    }

    /// The normalised conditions `[Q, 2 dof]` of full-plan queries (`starts`/`goals`
    /// `[Q, dof]` in data units), on the planner's device: what
    /// [`Trainer::sample_conditioned`] takes.
    pub fn query_conditions(&self, starts: &[f32], goals: &[f32]) -> Result<Tensor, TrainError> {
        if !matches!(self.config.policy, Policy::FullPlan) {
            return Err(TrainError::Data(
                "a chunk policy is conditioned on observations; use `rollout_conditions`".into(),
            ));
        }
        let q = self.check_queries(starts, goals, 1)? as i64;
        let d = self.dof as i64;
        let norm = |v: &[f32]| {
            self.normalizer
                .normalize(&Tensor::from_slice(v).reshape([q, d]))
        };
        Ok(Tensor::cat(&[norm(starts), norm(goals)], 1).to_device(self.device))
    }

    /// The normalised conditions `[N, (obs_steps + 1) dof]` a chunk policy met along
    /// `rollouts` (as [`Trainer::rollout`] returns them, `n` per goal of `goals`
    /// `[Q, dof]` in data units): one at each re-planning point (every `execute_steps`
    /// from the start, before the rollout's last position), exactly as the rollout
    /// formed it.
    pub fn rollout_conditions(
        &self,
        rollouts: &[Vec<f32>],
        goals: &[f32],
        n: usize,
    ) -> Result<Tensor, TrainError> {
        let Policy::Chunk(spec) = self.config.policy else {
            return Err(TrainError::Data(
                "a full-plan planner has no rollouts; use `query_conditions`".into(),
            ));
        };
        let (dof, obs) = (self.dof, spec.obs_steps);
        if n == 0 || rollouts.len() != goals.len() / dof * n {
            return Err(TrainError::Data(format!(
                "{} rollouts for {} goals at {n} each",
                rollouts.len(),
                goals.len() / dof
            )));
        }
        let mut rows: Vec<f32> = Vec::new();
        for (i, path) in rollouts.iter().enumerate() {
            let len = path.len() / dof;
            let goal = &goals[i / n * dof..(i / n + 1) * dof];
            let mut k = 0;
            while k + 1 < len {
                for j in 0..obs {
                    let p = (k + 1 + j).saturating_sub(obs);
                    rows.extend_from_slice(&path[p * dof..(p + 1) * dof]);
                }
                rows.extend_from_slice(goal);
                k += spec.execute_steps;
            }
        }
        let b = (rows.len() / ((obs + 1) * dof)) as i64;
        let d = dof as i64;
        let normalised = self
            .normalizer
            .normalize(&Tensor::from_slice(&rows).reshape([b, obs as i64 + 1, d]))
            .reshape([b, (obs as i64 + 1) * d]);
        Ok(normalised.to_device(self.device))
    }

    /// Samples from noise `x_t [B, dof, H]` under normalised conditions `cond [B, C]`
    /// (the policy's: (start, goal), or the observed positions and the goal) with
    /// `sampler`, pinning what the policy pins (the plan's endpoints when
    /// `inpaint_endpoints`, a chunk's observed positions when it includes them); returns
    /// normalised x₀ `[B, dof, H]`. With [`Weights::Training`] the call is
    /// differentiable in the training weights (distillation backpropagates through it);
    /// with [`Weights::Ema`] it runs without gradients, as planning does.
    pub fn sample_conditioned(
        &self,
        cond: &Tensor,
        x_t: Tensor,
        sampler: Sampler,
        weights: Weights,
    ) -> Tensor {
        let d = self.dof as i64;
        let b = cond.size()[0];
        let (head, tail) = match self.config.policy {
            Policy::FullPlan => (
                cond.narrow(1, 0, d).unsqueeze(2),
                cond.narrow(1, d, d).unsqueeze(2),
            ),
            Policy::Chunk(spec) => {
                let obs = spec.obs_steps as i64;
                (
                    cond.narrow(1, 0, obs * d)
                        .reshape([b, obs, d])
                        .permute([0, 2, 1]),
                    Tensor::new(),
                )
            }
        };
        let known = match self.config.policy {
            Policy::FullPlan if self.config.inpaint_endpoints => Known {
                head: Some(&head),
                tail: Some(&tail),
            },
            Policy::Chunk(spec) if spec.include_observed => Known {
                head: Some(&head),
                tail: None,
            },
            _ => Known::default(),
        };
        match weights {
            Weights::Ema => {
                let net = &self.ema_net;
                let denoiser = |x: &Tensor, t: &Tensor| net.forward(x, t, cond);
                self.diffusion.sample_pinned(&denoiser, x_t, sampler, known)
            }
            Weights::Training => {
                let net = &self.net;
                let denoiser = |x: &Tensor, t: &Tensor| net.forward(x, t, cond);
                self.diffusion
                    .sample_pinned_differentiable(&denoiser, x_t, sampler, known)
            }
        }
    }
}
