//! The timestep grids and solvers against closed forms: on Gaussian data the exact
//! denoiser is known and so is the probability-flow ODE's endpoint for every start,
//! so each deterministic grid must converge to that very sample as its calls grow;
//! the leading grid must reproduce the original DDIM loop bit for bit.

use ambient_nmp::diffusion::{Diffusion, Known, Prediction};
use ambient_nmp::sampler::{Grid, Sampler};
use ambient_nmp::schedule::NoiseSchedule;
use tch::{Device, Kind, Tensor};

/// libtorch's generator is process-wide and tests run on parallel threads.
static TORCH_RNG: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn rng_lock() -> std::sync::MutexGuard<'static, ()> {
    TORCH_RNG.lock().unwrap_or_else(|e| e.into_inner())
}

const T: usize = 100;
const GRIDS: [Grid; 4] = [Grid::Leading, Grid::Trailing, Grid::Linspace, Grid::Karras];

fn schedule() -> NoiseSchedule {
    NoiseSchedule::squaredcos_cap_v2(T)
}

fn diffusion(prediction: Prediction) -> Diffusion {
    Diffusion {
        schedule: schedule(),
        prediction,
        clip_sample: false,
    }
}

#[test]
fn every_grid_names_distinct_decreasing_steps_for_any_number_of_calls() {
    let s = schedule();
    for grid in GRIDS {
        for calls in 1..=T + 5 {
            let ts = grid.steps(calls, &s);
            assert_eq!(ts.len(), calls.min(T), "{grid:?} {calls}");
            assert!(
                ts.windows(2).all(|w| w[0] > w[1]),
                "{grid:?} {calls}: {ts:?}"
            );
            assert!(ts[0] < T, "{grid:?} {calls}: {ts:?}");
            if grid != Grid::Leading {
                assert_eq!(ts[0], T - 1, "{grid:?} {calls} starts at T − 1");
            }
            if matches!(grid, Grid::Linspace | Grid::Karras) && calls > 1 {
                assert_eq!(*ts.last().unwrap(), 0, "{grid:?} {calls} ends at t = 0");
            }
        }
        assert_eq!(grid.steps(T, &s), (0..T).rev().collect::<Vec<_>>());
    }
    // The leading grid of DDIM-10 never calls t = 99; trailing never calls t = 0.
    assert_eq!(Grid::Leading.steps(10, &s)[0], 90);
    assert_eq!(*Grid::Trailing.steps(10, &s).last().unwrap(), 9);
    // Karras puts half its calls at low noise (σ_t < 0.2), against two of ten on the
    // leading grid and one on the trailing one.
    let low = |g: Grid| {
        g.steps(10, &s)
            .iter()
            .filter(|&&t| s.sigma(t) < 0.2)
            .count()
    };
    assert_eq!(low(Grid::Leading), 2);
    assert_eq!(low(Grid::Trailing), 1);
    assert_eq!(low(Grid::Karras), 5, "{:?}", Grid::Karras.steps(10, &s));
}

/// The DDIM loop as it was before grids existed (leading spacing, η = 0), written out
/// here as the reference the leading grid must reproduce exactly.
fn original_ddim(
    d: &Diffusion,
    denoiser: &dyn Fn(&Tensor, &Tensor) -> Tensor,
    x_t: Tensor,
    steps: usize,
    known: Option<(&Tensor, &Tensor)>,
) -> Tensor {
    let pin = |x0: Tensor| -> Tensor {
        let Some((head, tail)) = known else { return x0 };
        let h = x0.size()[2];
        let x0 = x0.copy();
        x0.narrow(2, 0, 1).copy_(head);
        x0.narrow(2, h - 1, 1).copy_(tail);
        x0
    };
    let b = x_t.size()[0];
    let big_t = d.schedule.steps();
    let ratio = (big_t / steps.max(1)).max(1);
    let ts: Vec<usize> = (0..steps.min(big_t)).map(|i| i * ratio).rev().collect();
    let mut x = x_t;
    for &t in &ts {
        let out = denoiser(&x, &Tensor::full([b], t as i64, (Kind::Int64, Device::Cpu)));
        let (x0, eps) = d.split(&out, &x, t);
        let x0 = pin(x0);
        let abar_prev = if t >= ratio {
            d.schedule.alpha_bar(t - ratio)
        } else {
            1.0
        };
        x = x0 * abar_prev.sqrt() + eps * (1.0 - abar_prev).sqrt();
    }
    x
}

#[test]
fn the_leading_grid_reproduces_the_original_ddim_bit_for_bit() {
    let _rng = rng_lock();
    // A nonlinear, step-dependent stand-in for a network (float32, as plans are).
    let denoiser = |x: &Tensor, t: &Tensor| {
        let scale = (t.to_kind(Kind::Float) / 37.0 + 0.3).view([-1, 1, 1]);
        (x * scale).tanh() * 0.7 + x.roll([1], [2]) * 0.05
    };
    for prediction in [Prediction::Epsilon, Prediction::Sample, Prediction::V] {
        for clip in [false, true] {
            let d = Diffusion {
                clip_sample: clip,
                ..diffusion(prediction)
            };
            for steps in [1, 3, 10, 25, 100, 130] {
                tch::manual_seed(11);
                let x_t = Tensor::randn([6, 3, 16], (Kind::Float, Device::Cpu));
                let head = Tensor::randn([6, 3, 1], (Kind::Float, Device::Cpu));
                let tail = Tensor::randn([6, 3, 1], (Kind::Float, Device::Cpu));
                for pinned in [false, true] {
                    let known = pinned.then_some((&head, &tail));
                    let want = original_ddim(&d, &denoiser, x_t.copy(), steps, known);
                    let k = Known {
                        head: known.map(|k| k.0),
                        tail: known.map(|k| k.1),
                    };
                    let got = d.sample_pinned(&denoiser, x_t.copy(), Sampler::ddim(steps), k);
                    assert!(
                        got.equal(&want),
                        "{prediction:?} clip {clip} DDIM-{steps} pinned {pinned}: not bit-identical"
                    );
                }
            }
        }
    }
}

mod common;
use common::Gaussian;

/// The Gaussian's probability-flow map and its exact denoiser as a network would output it.
trait Exact {
    fn flow_to_clean(&self, x: &Tensor, abar: f64) -> Tensor;
    fn denoiser<'a>(
        &'a self,
        d: &'a Diffusion,
        scale: f64,
    ) -> impl Fn(&Tensor, &Tensor) -> Tensor + 'a;
}

impl Exact for Gaussian {
    /// The probability-flow ODE from x at ᾱ to the clean sample (σ = 0), exactly: in
    /// S's eigenbasis each coordinate's marginal is N(a m_i, a² s_i + σ²) and the flow
    /// is the monotone map between them, x0_i = m_i + sqrt(s_i / (a² s_i + σ²)) (x_i − a m_i).
    fn flow_to_clean(&self, x: &Tensor, abar: f64) -> Tensor {
        let (values, vectors) = self.s.linalg_eigh("L");
        let scale = (&values / (&values * abar + (1.0 - abar))).sqrt();
        let map = vectors.matmul(&scale.diag(0)).matmul(&vectors.tr());
        &self.m + (x - &self.m * abar.sqrt()).matmul(&map.tr())
    }

    fn denoiser<'a>(
        &'a self,
        d: &'a Diffusion,
        scale: f64,
    ) -> impl Fn(&Tensor, &Tensor) -> Tensor + 'a {
        move |x: &Tensor, t: &Tensor| {
            let abar = d.schedule.alpha_bar(t.int64_value(&[0]) as usize);
            let x0 = self.posterior_mean(x, abar) * scale;
            match d.prediction {
                Prediction::Sample => x0,
                Prediction::Epsilon => (x - x0 * abar.sqrt()) / (1.0 - abar).sqrt(),
                Prediction::V => (x * abar.sqrt() - x0) / (1.0 - abar).sqrt(),
            }
        }
    }
}

/// Root-mean-square distance of each sample from its exact flow endpoint, for the
/// exact denoiser scaled by `scale`.
fn flow_error(prediction: Prediction, sampler: Sampler, scale: f64) -> f64 {
    let g = Gaussian::new();
    let d = diffusion(prediction);
    tch::manual_seed(5);
    let x_t = Tensor::randn([4_000, 3], (Kind::Double, Device::Cpu));
    let exact = g.flow_to_clean(&x_t, d.schedule.alpha_bar(T - 1));
    let got = d.sample(&g.denoiser(&d, scale), x_t, sampler);
    (got - exact)
        .square()
        .mean(Kind::Double)
        .sqrt()
        .double_value(&[])
}

#[test]
fn each_deterministic_grid_converges_to_the_exact_flow_endpoint_as_calls_grow() {
    let _rng = rng_lock();
    let solvers = |grid: Grid, k: usize| {
        [
            Sampler::Ddim {
                steps: k,
                grid,
                eta: 0.0,
                eta_tail: None,
                final_passes: 0,
            },
            Sampler::DpmSolver2m {
                steps: k,
                grid,
                final_passes: 0,
            },
        ]
    };
    for prediction in [Prediction::Epsilon, Prediction::V] {
        for grid in [Grid::Trailing, Grid::Linspace, Grid::Karras] {
            for solver in 0..2 {
                let errors: Vec<f64> = [5, 10, 25, 50, 100]
                    .map(|k| flow_error(prediction, solvers(grid, k)[solver], 1.0))
                    .to_vec();
                assert!(
                    errors.windows(2).all(|w| w[1] < w[0]),
                    "{prediction:?} {grid:?} solver {solver}: errors {errors:?} must fall with calls"
                );
                // Calling every step leaves two intervals coarse: the first (t = 99 → 98
                // spans 3.4 in log-SNR) and the jump σ₀ = 0.025 → 0; about 2 % of the
                // samples' spread (~0.35) remains.
                assert!(
                    errors[4] < 0.01 && errors[0] > 5.0 * errors[4],
                    "{prediction:?} {grid:?} solver {solver}: {errors:?}"
                );
                let wrong = flow_error(prediction, solvers(grid, 100)[solver], 0.9);
                assert!(
                    wrong > 10.0 * errors[4],
                    "a wrong denoiser must be detected"
                );
            }
        }
        // Leading reaches the same endpoint only when it calls every step.
        let full = flow_error(prediction, Sampler::ddim(T), 1.0);
        assert!(full < 0.01, "{prediction:?}: {full}");
        assert!(flow_error(prediction, Sampler::ddim(10), 1.0) > 5.0 * full);
    }
}

#[test]
fn dpm_solver_2m_beats_ddim_per_call() {
    let _rng = rng_lock();
    let on = |grid: Grid, steps: usize| {
        let ddim = Sampler::Ddim {
            steps,
            grid,
            eta: 0.0,
            eta_tail: None,
            final_passes: 0,
        };
        let dpm = Sampler::DpmSolver2m {
            steps,
            grid,
            final_passes: 0,
        };
        (
            flow_error(Prediction::V, ddim, 1.0),
            flow_error(Prediction::V, dpm, 1.0),
        )
    };
    for grid in [Grid::Linspace, Grid::Karras] {
        for steps in [10, 20] {
            let (ddim, dpm) = on(grid, steps);
            assert!(dpm < ddim, "{grid:?} {steps}: DPM++2M {dpm} vs DDIM {ddim}");
        }
    }
}

#[test]
fn a_full_stochastic_tail_reproduces_the_gaussian_and_an_empty_one_is_deterministic() {
    let _rng = rng_lock();
    let g = Gaussian::new();
    let d = diffusion(Prediction::Epsilon);
    let denoiser = g.denoiser(&d, 1.0);
    let run = |sampler: Sampler, seed: i64| {
        tch::manual_seed(seed);
        let x_t = Tensor::randn([40_000, 3], (Kind::Double, Device::Cpu));
        d.sample(&denoiser, x_t, sampler)
    };
    let with = |eta: f64, eta_tail: Option<usize>| Sampler::Ddim {
        steps: T,
        grid: Grid::Linspace,
        eta,
        eta_tail,
        final_passes: 0,
    };
    // η = 1 on every step is DDPM's posterior step: the samples are N(m, S).
    let x = run(with(1.0, None), 2);
    let cov = Gaussian::covariance(&x);
    let mean_err = (x.mean_dim(0, false, Kind::Double) - &g.m)
        .abs()
        .max()
        .double_value(&[]);
    let cov_err = ((cov - &g.s).abs().max() / g.s.abs().max()).double_value(&[]);
    assert!(mean_err < 0.01 && cov_err < 0.1, "{mean_err} {cov_err}");
    // A stochastic tail of 0 steps is the deterministic sampler exactly.
    assert!(run(with(1.0, Some(0)), 2).equal(&run(with(0.0, None), 2)));
    assert!(!with(1.0, Some(0)).is_stochastic() && with(1.0, Some(3)).is_stochastic());
    // A tail of 3 differs from the deterministic plan only through its last 3 steps.
    let tail = run(with(1.0, Some(3)), 2);
    let ode = run(with(0.0, None), 2);
    let moved = (&tail - &ode)
        .square()
        .mean(Kind::Double)
        .sqrt()
        .double_value(&[]);
    assert!(moved > 0.0 && moved < 0.05, "{moved}");
}

#[test]
fn samplers_make_the_calls_they_declare_with_final_passes_at_t_zero() {
    let _rng = rng_lock();
    let d = diffusion(Prediction::Epsilon);
    for text in [
        "ddim:10",
        "ddim:10,grid=karras,final=5",
        "ddim:7,grid=trailing,eta=0.5,eta_tail=2",
        "dpm2m:10,grid=linspace,final=2",
        "ddpm",
    ] {
        let sampler: Sampler = text.parse().unwrap();
        let calls = std::cell::RefCell::new(Vec::new());
        let denoiser = |x: &Tensor, t: &Tensor| {
            calls.borrow_mut().push(t.int64_value(&[0]) as usize);
            x * 0.1
        };
        let _ = d.sample(
            &denoiser,
            Tensor::randn([2, 1, 4], (Kind::Float, Device::Cpu)),
            sampler,
        );
        let calls = calls.into_inner();
        assert_eq!(calls.len(), sampler.calls(T), "{text}: {calls:?}");
        let grid_part = match sampler {
            Sampler::Ddim {
                steps,
                grid,
                final_passes,
                ..
            }
            | Sampler::DpmSolver2m {
                steps,
                grid,
                final_passes,
            } => {
                assert!(calls[steps..].iter().all(|&t| t == 0), "{text}: {calls:?}");
                assert_eq!(calls.len() - steps, final_passes);
                grid.steps(steps, &d.schedule)
            }
            Sampler::Ddpm => (0..T).rev().collect(),
        };
        assert_eq!(&calls[..grid_part.len()], &grid_part[..], "{text}");
    }
}

#[test]
fn sampler_text_and_json_read_as_documented() {
    let s: Sampler = "ddim:10,grid=karras,eta=0.5,eta_tail=2,final=3"
        .parse()
        .unwrap();
    assert_eq!(
        s,
        Sampler::Ddim {
            steps: 10,
            grid: Grid::Karras,
            eta: 0.5,
            eta_tail: Some(2),
            final_passes: 3
        }
    );
    assert_eq!(s.label(T), "DDIM-10 karras η=0.5 (last 2) +3 at t=0");
    assert_eq!("ddpm".parse::<Sampler>().unwrap(), Sampler::Ddpm);
    for (bad, names) in [
        ("ddim:0", "K must be"),
        ("ddim:10,grid=cosine", "grid must be"),
        ("ddim:10,eta=2", "sampler.eta = 2"),
        ("dpm2m:10,eta=1", "unknown setting"),
        ("ddpm,final=2", "takes no settings"),
        ("euler:10", "expected ddpm"),
    ] {
        let e = bad.parse::<Sampler>().unwrap_err();
        assert!(e.contains(names), "{bad}: {e}");
    }
    // A checkpoint written before grids existed samples as it always did.
    let old: Sampler = serde_json::from_str(r#"{"kind": "ddim", "steps": 10}"#).unwrap();
    assert_eq!(old, Sampler::ddim(10));
    let round: Sampler = serde_json::from_str(&serde_json::to_string(&s).unwrap()).unwrap();
    assert_eq!(round, s);
}
