//! The PSD analysis on signals whose spectra are known in closed form.

use ambient_datasets::psd::average_psd;
use ambient_datasets::Bounds;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

fn bounds_of(plans: &[f32], dof: usize) -> Bounds {
    let mut lower = vec![f32::INFINITY; dof];
    let mut upper = vec![f32::NEG_INFINITY; dof];
    for (i, v) in plans.iter().enumerate() {
        lower[i % dof] = lower[i % dof].min(*v);
        upper[i % dof] = upper[i % dof].max(*v);
    }
    Bounds { lower, upper }
}

fn signals(n: usize, h: usize, walk: bool) -> Vec<f32> {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut out = Vec::with_capacity(n * h * 2);
    for _ in 0..n {
        let mut x = [0.0f32; 2];
        for _ in 0..h {
            for v in &mut x {
                let z: f32 = StandardNormal.sample(&mut rng);
                *v = if walk { *v + z } else { z };
            }
            out.extend(x);
        }
    }
    out
}

#[test]
fn white_noise_is_flat_and_a_random_walk_falls_as_f_to_the_minus_two() {
    let (n, h) = (2000, 64);
    let white = signals(n, h, false);
    let psd = average_psd(&white, n, h, 2, &bounds_of(&white, 2));
    assert!(psd.slope.abs() < 0.05, "white noise slope {}", psd.slope);
    // A random walk x_t = z_0 + … + z_t has Cov(x_s, x_t) = min(s, t) + 1, so its expected
    // periodogram is Σ_s Σ_t (min(s, t) + 1) cos(2πk(s − t)/H) / H: roughly f⁻², flattening
    // near Nyquist. The measured spectrum must have the same shape (normalisation is
    // affine: it scales every non-DC bin alike).
    let walk = signals(n, h, true);
    let psd = average_psd(&walk, n, h, 2, &bounds_of(&walk, 2));
    let expected: Vec<f64> = (1..=h / 2)
        .map(|k| {
            let w = std::f64::consts::TAU * k as f64 / h as f64;
            let mut acc = 0.0;
            for s in 0..h {
                for t in 0..h {
                    acc += (s.min(t) + 1) as f64 * (w * (s as f64 - t as f64)).cos();
                }
            }
            acc / h as f64
        })
        .collect();
    let scale = psd.power[0] / expected[0];
    for (k, (got, want)) in psd.power.iter().zip(&expected).enumerate() {
        let ratio = got / (want * scale);
        assert!(
            (ratio - 1.0).abs() < 0.1,
            "bin {}: {got} vs {}",
            k + 1,
            want * scale
        );
    }
    let (fit_slope, _) = {
        let f: Vec<f64> = (1..=h / 2).map(|k| (k as f64).log10()).collect();
        let p: Vec<f64> = expected.iter().map(|v| v.log10()).collect();
        let (mf, mp) = (
            f.iter().sum::<f64>() / f.len() as f64,
            p.iter().sum::<f64>() / p.len() as f64,
        );
        let sxy: f64 = f.iter().zip(&p).map(|(a, b)| (a - mf) * (b - mp)).sum();
        let sxx: f64 = f.iter().map(|a| (a - mf).powi(2)).sum();
        (sxy / sxx, mp)
    };
    assert!(
        (psd.slope - fit_slope).abs() < 0.05,
        "slope {} vs expected {fit_slope}",
        psd.slope
    );
    assert!(
        psd.slope < -1.5,
        "a random walk is red noise: {}",
        psd.slope
    );
    // Normalisation does not change the slope, only the intercept.
    let scaled: Vec<f32> = walk.iter().map(|v| 3.0 * v + 7.0).collect();
    let psd2 = average_psd(&scaled, n, h, 2, &bounds_of(&scaled, 2));
    assert!((psd2.slope - psd.slope).abs() < 1e-4);
    assert_eq!(psd.frequency.len(), h / 2);
}
