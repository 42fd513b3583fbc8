//! The VP Ambient loss on a Gaussian toy: its regression target, conditioned on x_t,
//! equals E[X0 | X_t] (x₀-prediction), E[Z | X_t] (ε-prediction) and E[V | X_t]
//! (v-prediction) in closed form, so each is minimised by the same network as the
//! denoising loss.

use ambient_nmp::diffusion::Prediction;
use ambient_nmp::loss::{ambient_rescaling, ambient_target_coefficients, buffered_t_min};
use ambient_nmp::schedule::NoiseSchedule;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

/// Least-squares fit y ≈ a + b x.
fn fit(x: &[f64], y: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    let b = sxy / sxx;
    (my - b * mx, b)
}

#[test]
fn ambient_targets_regress_to_the_posterior_mean() {
    // X0 ~ N(m, s²) in one dimension; E[X0 | x_t] = m + s² a / (a² s² + σ²) (x_t − a m).
    let (m, s) = (0.4f64, 0.3f64);
    let sched = NoiseSchedule::squaredcos_cap_v2(100);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let normal = Normal::new(0.0, 1.0).unwrap();
    for (t_min, t) in [(10usize, 30usize), (20, 60), (5, 90)] {
        let (sm, st) = (sched.sigma(t_min), sched.sigma(t));
        let a = (1.0 - st * st).sqrt();
        let gain = s * s * a / (a * a * s * s + st * st);
        for prediction in [Prediction::Sample, Prediction::Epsilon, Prediction::V] {
            let (ct, cm) = ambient_target_coefficients(prediction, st, sm);
            let n = 400_000;
            let (mut xs, mut ys) = (Vec::with_capacity(n), Vec::with_capacity(n));
            for _ in 0..n {
                let x0 = m + s * normal.sample(&mut rng);
                let x_m = (1.0 - sm * sm).sqrt() * x0 + sm * normal.sample(&mut rng);
                let x_t = ((1.0 - st * st) / (1.0 - sm * sm)).sqrt() * x_m
                    + ((st * st - sm * sm) / (1.0 - sm * sm)).sqrt() * normal.sample(&mut rng);
                xs.push(x_t);
                ys.push(ct * x_t + cm * x_m);
            }
            let (b0, b1) = fit(&xs, &ys);
            // E[target | x_t] is affine in x_t: compare with the closed form.
            let (e0, e1) = match prediction {
                Prediction::Sample => (m - gain * a * m, gain),
                Prediction::Epsilon => ((-a * (m - gain * a * m)) / st, (1.0 - a * gain) / st),
                Prediction::V => (-(m - gain * a * m) / st, (a - gain) / st),
            };
            // The v target is the x₀ one over σ_t: so is its sampling error.
            let spread = if prediction == Prediction::V {
                1.0 / st
            } else {
                1.0
            };
            let tol = 0.02 * spread * ambient_rescaling(prediction, st, sm).sqrt().max(1.0);
            assert!(
                (b0 - e0).abs() < tol && (b1 - e1).abs() < tol,
                "{prediction:?} t_min {t_min} t {t}: fit ({b0:.4}, {b1:.4}) vs ({e0:.4}, {e1:.4})"
            );
        }
    }
}

#[test]
fn the_buffer_excludes_steps_where_the_rescaling_explodes() {
    let sched = NoiseSchedule::squaredcos_cap_v2(100);
    for prediction in [Prediction::Sample, Prediction::Epsilon, Prediction::V] {
        for t_min in [5usize, 18, 40] {
            for buffer in [2.0, 10.0, 100.0] {
                let tb = buffered_t_min(&sched, prediction, t_min, buffer);
                assert!(tb >= t_min);
                let sm = sched.sigma(t_min);
                for t in tb + 1..100 {
                    assert!(ambient_rescaling(prediction, sched.sigma(t), sm) < buffer);
                }
                if tb > t_min {
                    assert!(ambient_rescaling(prediction, sched.sigma(tb), sm) >= buffer);
                }
            }
        }
    }
}
