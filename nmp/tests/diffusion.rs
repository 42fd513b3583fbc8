//! The samplers driven by the analytic optimal denoiser of a Gaussian: DDIM matches its
//! exact closed-form output law, fine DDIM and DDPM reproduce the Gaussian; the U-Net
//! has the right shapes and PyTorch's parameter names.

use ambient_nmp::diffusion::{Diffusion, Known, Prediction, Sampler};
use ambient_nmp::schedule::NoiseSchedule;
use ambient_nmp::unet::{ConditionalUnet1D, UnetConfig};
use tch::{Device, Kind, Tensor};

/// libtorch's generator is process-wide and tests run on parallel threads: every test
/// here holds this lock, so a test that reseeds gets the same noise each time.
static TORCH_RNG: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn rng_lock() -> std::sync::MutexGuard<'static, ()> {
    TORCH_RNG.lock().unwrap_or_else(|e| e.into_inner())
}

mod common;
use common::Gaussian;

fn diffusion(prediction: Prediction) -> Diffusion {
    Diffusion {
        schedule: NoiseSchedule::squaredcos_cap_v2(100),
        prediction,
        clip_sample: false,
    }
}

/// Samples with the analytic denoiser, scaled by `scale` (≠ 1 is deliberately wrong).
fn run(prediction: Prediction, sampler: Sampler, scale: f64) -> Tensor {
    tch::manual_seed(0);
    let g = Gaussian::new();
    let d = diffusion(prediction);
    let sched = d.schedule.clone();
    let denoiser = |x: &Tensor, t: &Tensor| {
        let step = t.int64_value(&[0]) as usize;
        let abar = sched.alpha_bar(step);
        let x0 = g.posterior_mean(x, abar) * scale;
        match prediction {
            Prediction::Sample => x0,
            Prediction::Epsilon => (x - x0 * abar.sqrt()) / (1.0 - abar).sqrt(),
            Prediction::V => (x * abar.sqrt() - x0) / (1.0 - abar).sqrt(),
        }
    };
    let x_t = Tensor::randn([40_000, 3], (Kind::Double, Device::Cpu));
    d.sample(&denoiser, x_t, sampler)
}

/// Largest mean error and relative covariance error of samples against (m, s).
fn errors(x: &Tensor, m: &Tensor, s: &Tensor) -> (f64, f64) {
    let mean_err = (x.mean_dim(0, false, Kind::Double) - m)
        .abs()
        .max()
        .double_value(&[]);
    let cov_err = ((Gaussian::covariance(x) - s).abs().max() / s.abs().max()).double_value(&[]);
    (mean_err, cov_err)
}

/// For Gaussian data every DDIM step is affine in x (x̂₀ = G x + c), so k-step DDIM from
/// N(0, I) yields exactly N(b, A Aᵀ) with x_out = A x_T + b; computed here in closed form.
fn ddim_exact_law(k: usize) -> (Tensor, Tensor) {
    let g = Gaussian::new();
    let sched = NoiseSchedule::squaredcos_cap_v2(100);
    let eye = Tensor::eye(3, (Kind::Double, Device::Cpu));
    let (mut a_map, mut b) = (eye.copy(), Tensor::zeros([3], (Kind::Double, Device::Cpu)));
    let ratio = 100 / k;
    for t in (0..k).map(|i| i * ratio).rev() {
        let abar = sched.alpha_bar(t);
        let (a, sig) = (abar.sqrt(), (1.0 - abar).sqrt());
        let kk = &g.s * abar + &eye * (1.0 - abar);
        let gain = (&g.s * a).matmul(&kk.inverse());
        let c = &g.m - gain.matmul(&g.m) * a;
        let prev = if t >= ratio {
            sched.alpha_bar(t - ratio)
        } else {
            1.0
        };
        let (ap, sp) = (prev.sqrt(), (1.0 - prev).sqrt());
        // x_prev = ap (G x + c) + sp ((I − a G) x − a c) / σ
        let step = &gain * ap + (&eye - &gain * a) * (sp / sig);
        let shift = &c * ap - &c * (a * sp / sig);
        b = step.matmul(&b) + shift;
        a_map = step.matmul(&a_map);
    }
    (b, a_map.matmul(&a_map.tr()))
}

#[test]
fn ddim_matches_its_closed_form_on_a_gaussian() {
    let _rng = rng_lock();
    for prediction in [Prediction::Epsilon, Prediction::Sample, Prediction::V] {
        for k in [10, 20] {
            let x = run(prediction, Sampler::ddim(k), 1.0);
            let (m, s) = ddim_exact_law(k);
            let (me, ce) = errors(&x, &m, &s);
            assert!(
                me < 0.01 && ce < 0.03,
                "{prediction:?} DDIM-{k}: {me}, {ce}"
            );
            let wrong = run(prediction, Sampler::ddim(k), 0.8);
            let (me, ce) = errors(&wrong, &m, &s);
            assert!(me > 0.02 || ce > 0.1, "a wrong denoiser must be detected");
        }
    }
}

#[test]
fn fine_ddim_and_ddpm_reproduce_the_gaussian() {
    let _rng = rng_lock();
    let g = Gaussian::new();
    for prediction in [Prediction::Epsilon, Prediction::Sample, Prediction::V] {
        // DDPM's fixed-small posterior variance ignores the uncertainty of x̂₀, which
        // shrinks the covariance by a few per cent at T = 100 (the bias vanishes as T
        // grows); DDIM over all 100 steps is tighter.
        for (sampler, tol) in [(Sampler::ddim(100), 0.05), (Sampler::Ddpm, 0.1)] {
            let (me, ce) = errors(&run(prediction, sampler, 1.0), &g.m, &g.s);
            assert!(
                me < 0.01 && ce < tol,
                "{prediction:?} {sampler:?}: {me}, {ce}"
            );
            let (me, ce) = errors(&run(prediction, sampler, 0.8), &g.m, &g.s);
            assert!(
                me > 0.02 || ce > 2.0 * tol,
                "a wrong denoiser must be detected"
            );
        }
    }
}

#[test]
fn unet_maps_plans_to_plans() {
    let _rng = rng_lock();
    let vs = tch::nn::VarStore::new(Device::Cpu);
    let cfg = UnetConfig {
        dof: 7,
        ..UnetConfig::default()
    };
    let net = ConditionalUnet1D::new(&vs.root(), &cfg, 14);
    let x = Tensor::randn([4, 7, 64], (Kind::Float, Device::Cpu));
    let t = Tensor::from_slice(&[0i64, 5, 50, 99]);
    let c = Tensor::randn([4, 14], (Kind::Float, Device::Cpu));
    let y = net.forward(&x, &t, &c);
    assert_eq!(y.size(), vec![4, 7, 64]);
    let names: Vec<String> = vs.variables().into_keys().collect();
    assert!(
        names.contains(&"down_modules.0.0.blocks.0.block.0.weight".to_string()),
        "{names:?}"
    );
    assert!(names.contains(&"up_modules.1.2.conv.weight".to_string()));
}

#[test]
fn pinned_sampling_hits_the_endpoints_and_leaves_independent_coordinates_alone() {
    let _rng = rng_lock();
    // Independent coordinates (diagonal S): the analytic denoiser acts coordinate-wise, so
    // pinning the ends must leave the middle coordinate's trajectory exactly as it is
    // without pinning (same noise), and the ends must come out exactly as pinned.
    let m = Tensor::from_slice(&[0.3f64, -0.2, 0.1]);
    let s = Tensor::from_slice(&[0.04f64, 0.09, 0.01]);
    for sampler in [Sampler::ddim(10), Sampler::Ddpm] {
        let d = diffusion(Prediction::Epsilon);
        let sched = d.schedule.clone();
        let denoiser = |x: &Tensor, t: &Tensor| {
            let abar = sched.alpha_bar(t.int64_value(&[0]) as usize);
            let a = abar.sqrt();
            let x0 = &m + (x - &m * a) * (&s * a) / (&s * abar + (1.0 - abar));
            (x - x0 * a) / (1.0 - abar).sqrt()
        };
        let n = 20_000;
        let first = Tensor::full([n, 1], 0.7, (Kind::Double, Device::Cpu));
        let last = Tensor::full([n, 1], -0.4, (Kind::Double, Device::Cpu));
        let draw = |known: Known| {
            tch::manual_seed(3);
            let x_t = Tensor::randn([n, 1, 3], (Kind::Double, Device::Cpu));
            d.sample_pinned(&denoiser, x_t, sampler, known)
                .reshape([n, 3])
        };
        let free = draw(Known::default());
        let pinned = draw(Known {
            head: Some(&first.unsqueeze(2)),
            tail: Some(&last.unsqueeze(2)),
        });
        let col = |x: &Tensor, j: i64| x.select(1, j);
        assert_eq!((col(&pinned, 0) - 0.7).abs().max().double_value(&[]), 0.0);
        assert_eq!((col(&pinned, 2) + 0.4).abs().max().double_value(&[]), 0.0);
        let gap = (col(&pinned, 1) - col(&free, 1))
            .abs()
            .max()
            .double_value(&[]);
        assert!(gap < 1e-12, "{sampler:?}: the middle moved by {gap}");
        // The free run's ends are not at the pinned values (the test has teeth).
        assert!(
            (col(&free, 0) - 0.7)
                .abs()
                .mean(Kind::Double)
                .double_value(&[])
                > 0.1
        );
    }
}

#[test]
fn every_prediction_target_maps_back_to_the_clean_sample_and_the_noise() {
    let _rng = rng_lock();
    tch::manual_seed(11);
    // f32, as training runs (the schedule's per-step coefficients are f32 tables).
    for prediction in [Prediction::Epsilon, Prediction::Sample, Prediction::V] {
        let d = diffusion(prediction);
        // Not t = 99: there √ᾱ ≈ 0.006 and ε-prediction's x̂₀ magnifies f32 rounding.
        for step in [0usize, 3, 40, 90] {
            let x0 = Tensor::randn([8, 2, 16], (Kind::Float, Device::Cpu));
            let z = Tensor::randn([8, 2, 16], (Kind::Float, Device::Cpu));
            let t = Tensor::full([8], step as i64, (Kind::Int64, Device::Cpu));
            let x_t = d.add_noise(&x0, &z, &t);
            let (x0_hat, z_hat) = d.split(&d.target(&x0, &z, &t), &x_t, step);
            let gap = |a: &Tensor, b: &Tensor| (a - b).abs().max().double_value(&[]);
            assert!(gap(&x0_hat, &x0) < 1e-5, "{prediction:?} t {step}: x0");
            assert!(gap(&z_hat, &z) < 1e-5, "{prediction:?} t {step}: eps");
        }
    }
}
