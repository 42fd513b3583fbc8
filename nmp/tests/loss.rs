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

/// The acceleration-weighted loss of one element, written out in f64 loops from its
/// definition: mean_k e² + λ mean_k (e[k+2] − 2 e[k+1] + e[k])² over channels.
fn residual_loss_by_hand(e: &[f64], channels: usize, horizon: usize, lambda: f64) -> f64 {
    let mut plain = 0.0;
    let mut accel = 0.0;
    for c in 0..channels {
        let row = &e[c * horizon..(c + 1) * horizon];
        plain += row.iter().map(|x| x * x).sum::<f64>();
        accel += row
            .windows(3)
            .map(|w| (w[2] - 2.0 * w[1] + w[0]).powi(2))
            .sum::<f64>();
    }
    plain / (channels * horizon) as f64 + lambda * accel / (channels * (horizon - 2)) as f64
}

#[test]
fn the_acceleration_term_is_its_definition_and_keeps_the_minimiser() {
    use ambient_nmp::loss::residual_loss;
    use tch::{Kind, Tensor};
    let (n, c, h) = (64usize, 3usize, 20usize);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let normal = Normal::new(0.0, 1.0).unwrap();
    // Rough targets (white noise about a rough mean), so a loss that smoothed the
    // prediction instead of the error would move its minimiser off the mean.
    let centre: Vec<f64> = (0..c * h).map(|_| normal.sample(&mut rng)).collect();
    let y: Vec<f64> = (0..n)
        .flat_map(|_| {
            centre
                .iter()
                .map(|m| m + 0.5 * normal.sample(&mut rng))
                .collect::<Vec<_>>()
        })
        .collect();
    let targets = Tensor::from_slice(&y).view([n as i64, c as i64, h as i64]);
    for lambda in [0.0f64, 1.0, 30.0] {
        let weights = Tensor::full([n as i64], lambda, (Kind::Double, tch::Device::Cpu));
        // The tensor function against the hand-written definition.
        let p0: Vec<f64> = (0..c * h).map(|_| normal.sample(&mut rng)).collect();
        let p = Tensor::from_slice(&p0).view([1, c as i64, h as i64]);
        let got = residual_loss(&(&p - &targets), Some(&weights));
        for i in 0..n {
            let e: Vec<f64> = (0..c * h).map(|k| p0[k] - y[i * c * h + k]).collect();
            let want = residual_loss_by_hand(&e, c, h, lambda);
            let g = got.double_value(&[i as i64]);
            assert!(
                (g - want).abs() < 1e-9 * want.max(1.0),
                "λ = {lambda}: {g} vs {want}"
            );
        }
        // The minimiser over one shared prediction is the targets' mean for every λ:
        // the gradient vanishes there and not at a smoothed mean.
        let gradient_at = |point: &Tensor| {
            let p = point.detach().set_requires_grad(true);
            residual_loss(&(&p - &targets), Some(&weights))
                .mean(Kind::Double)
                .backward();
            p.grad().square().sum(Kind::Double).sqrt().double_value(&[])
        };
        let mean = targets.mean_dim([0i64].as_slice(), true, Kind::Double);
        let at_mean = gradient_at(&mean);
        assert!(
            at_mean < 1e-12,
            "λ = {lambda}: |∇| = {at_mean:e} at the mean"
        );
        let smoothed = (mean.roll([1i64].as_slice(), [2i64].as_slice())
            + &mean * 2.0
            + mean.roll([-1i64].as_slice(), [2i64].as_slice()))
            / 4.0;
        let at_smoothed = gradient_at(&smoothed);
        assert!(
            at_smoothed > 1e-2,
            "λ = {lambda}: |∇| = {at_smoothed:e} off the mean"
        );
    }
}
