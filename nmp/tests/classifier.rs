//! The t_min classifier on data whose answer is known: D_q = D_p + high-frequency
//! jitter of amplitude A. Noise hides larger jitter only at higher noise levels, so
//! large A gives a large t_min, per-sample t_min separates large from small A within one
//! dataset, and with A = 0 (same distribution) the classifier cannot tell the
//! datasets apart at any step and t_min is 0.

use ambient_nmp::classifier::{annotate, first_crossing, ClassifierConfig};
use ambient_nmp::diffusion::{Diffusion, Prediction};
use ambient_nmp::schedule::NoiseSchedule;
use tch::{Device, Kind, Tensor};

const H: i64 = 32;

/// Smooth random curves `[n, 2, H]` in about [−0.7, 0.7], plus jitter of amplitude `a`.
fn curves(n: i64, a: f64, seed: i64) -> Tensor {
    tch::manual_seed(seed);
    let s = Tensor::linspace(0.0, 1.0, H, (Kind::Float, Device::Cpu));
    let phase = Tensor::rand([n, 2, 1], (Kind::Float, Device::Cpu)) * std::f64::consts::TAU;
    let amp = Tensor::rand([n, 2, 1], (Kind::Float, Device::Cpu)) * 0.5 + 0.2;
    let smooth = (s.view([1, 1, H]) * 3.0 + phase).sin() * amp;
    let jitter = Tensor::randn([n, 2, H], (Kind::Float, Device::Cpu)) * a;
    smooth + jitter
}

fn annotate_with(dq: &Tensor) -> (usize, Vec<f64>, Vec<usize>) {
    let diffusion = Diffusion {
        schedule: NoiseSchedule::squaredcos_cap_v2(100),
        prediction: Prediction::Epsilon,
        clip_sample: false,
    };
    let cfg = ClassifierConfig {
        down_dims: vec![16, 32],
        step_embed_dim: 16,
        // Measured: at 800 steps t_min is 37 with large jitter and E_q[c] at t = 0 is
        // 0.04, as at 1,500 (0.01); at 500 the classifier has not separated yet (0.17).
        steps: 800,
        batch_size: 128,
        ..ClassifierConfig::default()
    };
    let dp = curves(400, 0.0, 1);
    let ann = annotate(&dp, dq, &diffusion, &cfg, &|_, _| {});
    assert_eq!(ann.sample_sigma_tmin.len(), dq.size()[0] as usize);
    assert_eq!(ann.t_min, first_crossing(&ann.mean_q, 0.45));
    assert!((ann.sigma_tmin - diffusion.schedule.sigma(ann.t_min)).abs() < 1e-12);
    let steps = ann
        .sample_sigma_tmin
        .iter()
        .map(|&s| diffusion.schedule.step_at_sigma(s))
        .collect();
    (ann.t_min, ann.mean_q, steps)
}

#[test]
fn t_min_reflects_how_much_noise_hides_the_jitter() {
    tch::set_num_threads(2);
    let (t_large, q_large, _) = annotate_with(&curves(400, 0.3, 2));
    let (t_none, q_none, _) = annotate_with(&curves(400, 0.0, 2));
    assert!(
        t_large >= 15,
        "large jitter survives moderate noise (t_min {t_large})"
    );
    assert!(t_none <= 2, "indistinguishable data give t_min {t_none}");
    // The classifier separates clearly at low noise, and not at all at high noise.
    assert!(q_large[0] < 0.1, "E_q[c] at t = 0: {}", q_large[0]);
    for q in [&q_large, &q_none] {
        assert!((q[99] - 0.5).abs() < 0.1, "E_q[c] at t = 99: {}", q[99]);
    }
    // Per-sample annotations tell large-jitter samples from small-jitter ones.
    let mixed = Tensor::cat(&[curves(200, 0.3, 3), curves(200, 0.03, 4)], 0);
    let (_, _, steps) = annotate_with(&mixed);
    let mean = |v: &[usize]| v.iter().sum::<usize>() as f64 / v.len() as f64;
    let (big, small) = (mean(&steps[..200]), mean(&steps[200..]));
    assert!(
        big > small + 5.0,
        "per-sample t_min: {big:.1} (A = 0.3) vs {small:.1} (A = 0.03)"
    );
}
