//! K runs trained together as one member-batched network against one run trained
//! alone, on the same machine in one process (`ambient bench nmp --members K`).
//!
//! Both sides are the product's trainers ([`MemberTrainer`] and [`Trainer`]) on
//! synthetic data of the config's shape (50 D_p and 5,000 D_q straight-line plans,
//! co-trained at α = 0.5 so that every batch mixes both), with the config's network,
//! batch size, policy and optimiser; every step builds its batches, runs forward and
//! backward, and updates AdamW and the EMA. K runs trained separately take K times the
//! solo step, so K members train `K × separate / together` times faster together. The
//! same comparison for sampling: `samples` plans (DDIM) from every member at once
//! ([`ambient_nmp::members::MemberSampler`]) against the same from one alone.

use std::time::Instant;

use rand::{Rng, SeedableRng};

use ambient_nmp::members::MemberTrainer;
use ambient_nmp::recipe::{Quality, Recipe, Source};
use ambient_nmp::trainer::{TrainConfig, TrainSource, Trainer};

use crate::LabError;

type Result<T> = std::result::Result<T, LabError>;

/// Synthetic plans of `horizon` waypoints in a 5 m square (the maze's units).
fn lines(
    name: &str,
    quality: Quality,
    n: usize,
    horizon: usize,
    dof: usize,
    seed: u64,
) -> TrainSource {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut plans = Vec::with_capacity(n * horizon * dof);
    for _ in 0..n {
        let a: Vec<f32> = (0..dof).map(|_| rng.gen_range(0.0..5.0)).collect();
        let b: Vec<f32> = (0..dof).map(|_| rng.gen_range(0.0..5.0)).collect();
        for k in 0..horizon {
            let s = k as f32 / (horizon - 1).max(1) as f32;
            plans.extend((0..dof).map(|d| a[d] + s * (b[d] - a[d])));
        }
    }
    TrainSource {
        source: Source {
            name: name.into(),
            len: n,
            quality,
            weight: 1.0,
            annotation: None,
        },
        plans,
        durations: vec![8.0; n],
        horizon,
        dof,
    }
}

fn trainer(train: &TrainConfig, horizon: usize, seed: u64, device: tch::Device) -> Result<Trainer> {
    let dof = train.model.dof as usize;
    let config = TrainConfig {
        recipe: Recipe::Cotrain { alpha: 0.5 },
        seed,
        ..train.clone()
    };
    let sources = vec![
        lines("dp", Quality::P, 50, horizon, dof, 1),
        lines("dq", Quality::Q, 5000, horizon, dof, 2),
    ];
    Ok(Trainer::new(config, sources, device)?)
}

/// Median and mean seconds of a set of timed calls.
#[derive(Clone, Copy)]
struct Timing {
    median: f64,
    mean: f64,
}

impl Timing {
    fn of(mut v: Vec<f64>) -> Self {
        v.sort_by(f64::total_cmp);
        Self {
            median: v[v.len() / 2],
            mean: v.iter().sum::<f64>() / v.len() as f64,
        }
    }
}

/// Seconds per call of `a` and of `b` over `repeats` timed calls each, taken in
/// alternation (a, b, a, b, …) after `WARM_UP` untimed calls of each, so that the
/// machine's drift over the run (this VM's step times wander by ±30 % over minutes)
/// falls on both alike.
fn alternating(
    repeats: usize,
    mut a: impl FnMut() -> Result<()>,
    mut b: impl FnMut() -> Result<()>,
) -> Result<(Timing, Timing)> {
    const WARM_UP: usize = 3;
    for _ in 0..WARM_UP {
        a()?;
        b()?;
    }
    let (mut ta, mut tb) = (Vec::with_capacity(repeats), Vec::with_capacity(repeats));
    for _ in 0..repeats {
        let t0 = Instant::now();
        a()?;
        ta.push(t0.elapsed().as_secs_f64());
        let t0 = Instant::now();
        b()?;
        tb.push(t0.elapsed().as_secs_f64());
    }
    Ok((Timing::of(ta), Timing::of(tb)))
}

/// The figures of one members run (`ambient bench nmp --members K`).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct MembersReport {
    pub command: String,
    pub members: usize,
    /// Median seconds of one step of all members together.
    pub together_s_per_step: f64,
    /// Median seconds of one step of one member alone.
    pub separate_s_per_step: f64,
    /// Mean seconds of one step together: what a long run pays, slow steps included.
    pub together_mean_s_per_step: f64,
    /// Mean seconds of one step alone.
    pub separate_mean_s_per_step: f64,
    /// `members × separate / together`.
    pub speedup: f64,
    pub batch_size: usize,
    pub horizon: usize,
    pub parameters_per_member: i64,
    pub threads: i32,
    /// Where the networks trained and sampled (`cpu`, `cuda:0`).
    pub device: String,
    pub repeats: usize,
    /// Plans each member samples (DDIM, its config's steps) in the sampling figures.
    pub sampling_plans: usize,
    /// Seconds to sample `sampling_plans` plans from every member at once.
    pub sampling_together_s: f64,
    /// Seconds to sample `sampling_plans` plans from one member alone.
    pub sampling_separate_s: f64,
    /// `members × sampling_separate / sampling_together`.
    pub sampling_speedup: f64,
}

/// What `bench nmp --members` times, and where.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MembersSettings {
    /// Runs trained together.
    pub members: usize,
    /// Timed steps of each side (median reported).
    pub repeats: usize,
    /// Plans each member samples in the sampling figures (0: none).
    pub samples: usize,
    /// libtorch's intra-op threads.
    pub threads: i32,
    pub device: tch::Device,
}

/// Times `members` runs of `train` together and one alone.
pub fn run(
    train: &TrainConfig,
    horizon: usize,
    settings: &MembersSettings,
    command: String,
) -> Result<MembersReport> {
    let MembersSettings {
        members,
        repeats,
        samples,
        threads,
        device,
    } = *settings;
    let at_least_one = |name: &str, v: i64| {
        if v < 1 {
            Err(LabError::Config(format!("{name}: {v} (need at least 1)")))
        } else {
            Ok(())
        }
    };
    at_least_one("--members", members as i64)?;
    at_least_one("--repeats", repeats as i64)?;
    at_least_one("--threads", threads as i64)?;
    tch::set_num_threads(threads);
    let mut solo = trainer(train, horizon, 0, device)?;
    let parameters_per_member = solo.parameter_count();
    let runs = (0..members as u64)
        .map(|k| trainer(train, horizon, k, device))
        .collect::<Result<Vec<_>>>()?;
    let mut together = MemberTrainer::new(runs)?;
    let (train_together, train_separate) = alternating(
        repeats,
        || {
            together.train_step()?;
            Ok(())
        },
        || {
            solo.train_step();
            Ok(())
        },
    )?;
    let runs = together.into_runs()?;
    // Sampling: `samples` queries (one plan each) from every member at once, against
    // the same from one member alone.
    let (mut sampling_together_s, mut sampling_separate_s) = (f64::NAN, f64::NAN);
    if samples > 0 && matches!(train.policy, ambient_nmp::policy::Policy::FullPlan) {
        let dof = train.model.dof as usize;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut ends = || -> Vec<f32> {
            (0..samples * dof)
                .map(|_| rng.gen_range(0.5..4.5))
                .collect()
        };
        let (starts, goals) = (ends(), ends());
        let seeds: Vec<u64> = (0..members as u64).collect();
        let sampler = ambient_nmp::members::MemberSampler::new(runs.iter().collect())?;
        let (t, s) = alternating(
            repeats,
            || {
                sampler.sample(&starts, &goals, 1, &seeds)?;
                Ok(())
            },
            || {
                let _ = runs[0].sample(&starts, &goals, 1, 0)?;
                Ok(())
            },
        )?;
        (sampling_together_s, sampling_separate_s) = (t.median, s.median);
    }
    Ok(MembersReport {
        command,
        members,
        together_s_per_step: train_together.median,
        separate_s_per_step: train_separate.median,
        together_mean_s_per_step: train_together.mean,
        separate_mean_s_per_step: train_separate.mean,
        speedup: members as f64 * train_separate.median / train_together.median,
        batch_size: train.batch_size,
        horizon,
        parameters_per_member,
        threads,
        device: match device {
            tch::Device::Cuda(i) => format!("cuda:{i}"),
            _ => "cpu".into(),
        },
        repeats,
        sampling_plans: samples,
        sampling_together_s,
        sampling_separate_s,
        sampling_speedup: members as f64 * sampling_separate_s / sampling_together_s,
    })
}
