//! The noise schedule against its closed form, and the recipe sampler against the
//! paper's admissibility rule and re-weighting formula (chi-square goodness of fit).

use ambient_nmp::recipe::*;
use ambient_nmp::schedule::NoiseSchedule;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use statrs::distribution::{ChiSquared, ContinuousCDF};

const T: usize = 100;

#[test]
fn cosine_schedule_matches_its_closed_form() {
    let s = NoiseSchedule::squaredcos_cap_v2(T);
    let f = |x: f64| {
        ((x + 0.008) / 1.008 * std::f64::consts::FRAC_PI_2)
            .cos()
            .powi(2)
    };
    for t in 0..T {
        let beta = (1.0 - f((t + 1) as f64 / T as f64) / f(t as f64 / T as f64)).min(0.999);
        assert!((s.beta(t) - beta).abs() < 1e-15);
        // Unclipped steps telescope: abar_t = f((t+1)/T) / f(0).
        if beta < 0.999 {
            let closed = f((t + 1) as f64 / T as f64) / f(0.0);
            assert!((s.alpha_bar(t) - closed).abs() < 1e-12, "step {t}");
        }
        assert!((s.sigma(t) - (1.0 - s.alpha_bar(t)).sqrt()).abs() < 1e-15);
    }
    assert!(s.sigma(0) < 0.03 && s.sigma(T - 1) > 0.9999);
    assert!(
        (1..T).all(|t| s.sigma(t) > s.sigma(t - 1)),
        "sigma strictly increases"
    );
}

#[test]
fn sigma_and_steps_round_trip() {
    let s = NoiseSchedule::squaredcos_cap_v2(T);
    for t in 0..T {
        assert_eq!(s.step_at_sigma(s.sigma(t)), t);
    }
    assert_eq!(s.step_at_sigma(0.0), 0);
    assert_eq!(s.step_at_sigma(1.0), T - 1);
    // Between two steps, the nearer one wins.
    for t in 0..T - 1 {
        let (a, b) = (s.sigma(t), s.sigma(t + 1));
        assert_eq!(s.step_at_sigma(a + 0.4 * (b - a)), t);
        assert_eq!(s.step_at_sigma(a + 0.6 * (b - a)), t + 1);
    }
}

fn source(
    name: &str,
    len: usize,
    quality: Quality,
    weight: f64,
    annotation: Option<StepAnnotation>,
) -> Source {
    Source {
        name: name.into(),
        len,
        quality,
        weight,
        annotation,
    }
}

/// Pearson's chi-square p-value of `counts` against `expected` probabilities.
fn chi_square_p(counts: &[f64], expected: &[f64]) -> f64 {
    let n: f64 = counts.iter().sum();
    let (stat, k) = counts
        .iter()
        .zip(expected)
        .filter(|(_, &p)| p > 0.0)
        .fold((0.0, 0), |(s, k), (&c, &p)| {
            (s + (c - n * p).powi(2) / (n * p), k + 1)
        });
    1.0 - ChiSquared::new((k - 1) as f64).unwrap().cdf(stat)
}

fn three_sources(schedule: &NoiseSchedule) -> Vec<Source> {
    // Per-sample annotations: sample i of dq2 has t_min = i % 60, t_max = i % 7.
    let n2 = 300;
    let t_min: Vec<usize> = (0..n2).map(|i| i % 60).collect();
    let t_max: Vec<usize> = (0..n2).map(|i| i % 7).collect();
    vec![
        source("dp", 50, Quality::P, 2.0, None),
        source(
            "dq1",
            1000,
            Quality::Q,
            1.0,
            Some(StepAnnotation::from_sigmas(schedule, 0.3, 0.05).unwrap()),
        ),
        source(
            "dq2",
            n2,
            Quality::Q,
            0.5,
            Some(StepAnnotation::PerSample { t_min, t_max }),
        ),
    ]
}

fn admissible(s: &Source, i: usize, t: usize) -> bool {
    match &s.annotation {
        None => true,
        Some(StepAnnotation::Dataset { t_min, t_max }) => t < *t_max || t > *t_min,
        Some(StepAnnotation::PerSample { t_min, t_max }) => t < t_max[i] || t > t_min[i],
    }
}

#[test]
fn ambient_never_draws_suboptimal_data_at_a_forbidden_step() {
    let schedule = NoiseSchedule::squaredcos_cap_v2(T);
    let sources = three_sources(&schedule);
    for weighting in [Weighting::Uniform, Weighting::Datasets] {
        let sampler = BatchSampler::new(Recipe::Ambient { weighting }, sources.clone(), T).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for _ in 0..200_000 {
            let d = sampler.draw(&mut rng);
            let s = &sources[d.dataset];
            assert!(
                admissible(s, d.index, d.t),
                "{} sample {} at t = {}",
                s.name,
                d.index,
                d.t
            );
            // The Ambient loss applies exactly to D_q used above t_min (and not below t_max).
            let expect_tmin = match &s.annotation {
                None => None,
                Some(StepAnnotation::Dataset { t_min, t_max }) => {
                    (d.t > *t_min && d.t >= *t_max).then_some(*t_min)
                }
                Some(StepAnnotation::PerSample { t_min, t_max }) => {
                    (d.t > t_min[d.index] && d.t >= t_max[d.index]).then_some(t_min[d.index])
                }
            };
            assert_eq!(d.t_min, expect_tmin);
        }
    }
}

#[test]
fn ambient_source_frequencies_follow_the_reweighting_equation() {
    let schedule = NoiseSchedule::squaredcos_cap_v2(T);
    let sources = three_sources(&schedule);
    let counts_at = |t: usize| -> Vec<f64> {
        sources
            .iter()
            .map(|s| (0..s.len).filter(|&i| admissible(s, i, t)).count() as f64)
            .collect()
    };
    for weighting in [Weighting::Uniform, Weighting::Datasets] {
        // Expected P(dataset) = (1/T) Σ_t P(dataset | t), with P(d | t) proportional to
        // the admissible count (uniform) or to w_d over S_t (re-weighting).
        let mut expected = vec![0.0; sources.len()];
        for t in 0..T {
            let n = counts_at(t);
            let w: Vec<f64> = sources
                .iter()
                .zip(&n)
                .map(|(s, &c)| match weighting {
                    Weighting::Uniform => c,
                    Weighting::Datasets => {
                        if c > 0.0 {
                            s.weight
                        } else {
                            0.0
                        }
                    }
                })
                .collect();
            let total: f64 = w.iter().sum();
            for (e, wi) in expected.iter_mut().zip(&w) {
                *e += wi / total / T as f64;
            }
        }
        let sampler = BatchSampler::new(Recipe::Ambient { weighting }, sources.clone(), T).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let mut counts = vec![0.0; sources.len()];
        for _ in 0..300_000 {
            counts[sampler.draw(&mut rng).dataset] += 1.0;
        }
        let p = chi_square_p(&counts, &expected);
        assert!(
            p > 1e-3,
            "{weighting:?}: counts {counts:?} vs {expected:?} (p = {p})"
        );
        // The test can fail: the other weighting's frequencies are rejected.
        let other = if weighting == Weighting::Uniform {
            Weighting::Datasets
        } else {
            Weighting::Uniform
        };
        let wrong =
            BatchSampler::new(Recipe::Ambient { weighting: other }, sources.clone(), T).unwrap();
        let mut counts = vec![0.0; sources.len()];
        for _ in 0..300_000 {
            counts[wrong.draw(&mut rng).dataset] += 1.0;
        }
        assert!(chi_square_p(&counts, &expected) < 1e-6);
    }
}

#[test]
fn samples_within_a_dataset_are_uniform_over_the_admissible_ones() {
    let schedule = NoiseSchedule::squaredcos_cap_v2(T);
    let sources = three_sources(&schedule);
    let sampler = BatchSampler::new(
        Recipe::Ambient {
            weighting: Weighting::Uniform,
        },
        sources.clone(),
        T,
    )
    .unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    // At step 40, dq2's admissible samples are those with t_min < 40 or t_max > 40.
    let adm: Vec<usize> = (0..300)
        .filter(|&i| admissible(&sources[2], i, 40))
        .collect();
    let mut counts = vec![0.0; 300];
    let mut n = 0;
    while n < 100_000 {
        let d = sampler.draw(&mut rng);
        if d.dataset == 2 && d.t == 40 {
            counts[d.index] += 1.0;
            n += 1;
        }
    }
    let expected: Vec<f64> = (0..300)
        .map(|i| {
            if adm.contains(&i) {
                1.0 / adm.len() as f64
            } else {
                0.0
            }
        })
        .collect();
    assert!(counts
        .iter()
        .zip(&expected)
        .all(|(c, e)| *e > 0.0 || *c == 0.0));
    assert!(chi_square_p(&counts, &expected) > 1e-3);
}

#[test]
fn cotraining_and_filtering_draw_by_alpha_and_weights() {
    let schedule = NoiseSchedule::squaredcos_cap_v2(T);
    let sources = three_sources(&schedule);
    let alpha = 0.019;
    let sampler = BatchSampler::new(Recipe::Cotrain { alpha }, sources.clone(), T).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let mut counts = vec![0.0; 3];
    let mut steps = vec![0.0; T];
    for _ in 0..300_000 {
        let d = sampler.draw(&mut rng);
        counts[d.dataset] += 1.0;
        steps[d.t] += 1.0;
        assert_eq!(d.t_min, None);
    }
    // D_q's 1 - alpha is shared 1.0 : 0.5 by weight.
    let expected = [alpha, (1.0 - alpha) * 2.0 / 3.0, (1.0 - alpha) / 3.0];
    assert!(chi_square_p(&counts, &expected) > 1e-3, "{counts:?}");
    assert!(
        chi_square_p(&steps, &[1.0 / T as f64; T]) > 1e-3,
        "steps are uniform"
    );

    let filter = BatchSampler::new(Recipe::Filter, sources, T).unwrap();
    assert!((0..10_000).all(|_| filter.draw(&mut rng).dataset == 0));
}

#[test]
fn the_ablation_uses_suboptimal_data_only_above_t_min() {
    let schedule = NoiseSchedule::squaredcos_cap_v2(T);
    let ann = StepAnnotation::from_sigmas(&schedule, 0.2, 0.0).unwrap();
    let StepAnnotation::Dataset { t_min, .. } = ann else {
        unreachable!()
    };
    let sources = vec![
        source("dp", 50, Quality::P, 1.0, None),
        source("dq", 500, Quality::Q, 1.0, Some(ann)),
    ];
    let sampler = BatchSampler::new(Recipe::AblationAboveTmin, sources, T).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for _ in 0..50_000 {
        let d = sampler.draw(&mut rng);
        assert_eq!(d.dataset == 1, d.t > t_min, "t = {} (t_min {t_min})", d.t);
    }
}

#[test]
fn bad_recipes_are_clear_errors() {
    let schedule = NoiseSchedule::squaredcos_cap_v2(T);
    let sources = three_sources(&schedule);
    let e = BatchSampler::new(Recipe::Cotrain { alpha: 1.5 }, sources.clone(), T).unwrap_err();
    assert_eq!(e.to_string(), "co-training alpha = 1.5: must lie in [0, 1]");
    let e = StepAnnotation::from_sigmas(&schedule, 1.2, 0.0).unwrap_err();
    assert_eq!(e.to_string(), "sigma_tmin = 1.2: must lie in [0, 1]");
    let e = StepAnnotation::from_sigmas(&schedule, 0.1, -0.1).unwrap_err();
    assert!(e.to_string().starts_with("sigma_tmax = -0.1"));
    let mut unannotated = sources.clone();
    unannotated[1].annotation = None;
    let e = BatchSampler::new(
        Recipe::Ambient {
            weighting: Weighting::Uniform,
        },
        unannotated,
        T,
    )
    .unwrap_err();
    assert!(e.to_string().contains("`dq1`"));
    let mut short = sources;
    short[2].len = 301;
    let e = BatchSampler::new(Recipe::Filter, short, T).unwrap_err();
    assert!(
        e.to_string().contains("300 per-sample annotations for 301"),
        "{e}"
    );
}

const LOW_NOISE: ambient_nmp::timesteps::TimestepDensity =
    ambient_nmp::timesteps::TimestepDensity::LowNoise {
        fraction: 0.5,
        below: 10,
    };

fn every_recipe() -> Vec<Recipe> {
    vec![
        Recipe::Filter,
        Recipe::Cotrain { alpha: 0.3 },
        Recipe::Ambient {
            weighting: Weighting::Uniform,
        },
        Recipe::Ambient {
            weighting: Weighting::Datasets,
        },
        Recipe::AblationAboveTmin,
    ]
}

#[test]
fn a_low_noise_step_density_draws_steps_as_stated_under_every_recipe() {
    let schedule = NoiseSchedule::squaredcos_cap_v2(T);
    let expected: Vec<f64> = (0..T).map(|t| LOW_NOISE.probability(t, T)).collect();
    assert!((expected.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    for recipe in every_recipe() {
        let sampler = BatchSampler::new(recipe, three_sources(&schedule), T)
            .unwrap()
            .with_timesteps(LOW_NOISE)
            .unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        let mut steps = vec![0.0; T];
        for _ in 0..200_000 {
            steps[sampler.draw(&mut rng).t] += 1.0;
        }
        let p = chi_square_p(&steps, &expected);
        assert!(p > 1e-3, "{recipe:?}: p = {p}");
        // About half the draws at t < 10, against a tenth for uniform steps.
        let low: f64 = steps[..10].iter().sum::<f64>() / 200_000.0;
        assert!((low - 0.55).abs() < 0.01, "{recipe:?}: {low}");
        assert!(chi_square_p(&steps, &[1.0 / T as f64; T]) < 1e-6);
    }
}

/// P(dataset | t) for one recipe, from its rule alone (not from the sampler).
fn data_at_step(recipe: Recipe, sources: &[Source], t: usize) -> Vec<f64> {
    let n: Vec<f64> = sources
        .iter()
        .map(|s| (0..s.len).filter(|&i| admissible(s, i, t)).count() as f64)
        .collect();
    let normalise = |w: Vec<f64>| {
        let total: f64 = w.iter().sum();
        w.into_iter().map(|x| x / total).collect::<Vec<_>>()
    };
    let q_weight: f64 = sources
        .iter()
        .filter(|s| s.quality == Quality::Q)
        .map(|s| s.weight)
        .sum();
    match recipe {
        Recipe::Filter => normalise(
            sources
                .iter()
                .map(|s| (s.quality == Quality::P) as u8 as f64)
                .collect(),
        ),
        Recipe::Cotrain { alpha } => sources
            .iter()
            .map(|s| match s.quality {
                Quality::P => alpha,
                Quality::Q => (1.0 - alpha) * s.weight / q_weight,
            })
            .collect(),
        Recipe::Ambient {
            weighting: Weighting::Uniform,
        } => normalise(n),
        Recipe::Ambient {
            weighting: Weighting::Datasets,
        } => normalise(
            sources
                .iter()
                .zip(&n)
                .map(|(s, &c)| if c > 0.0 { s.weight } else { 0.0 })
                .collect(),
        ),
        Recipe::AblationAboveTmin => {
            let above = |s: &Source, i: usize| match &s.annotation {
                Some(StepAnnotation::Dataset { t_min, .. }) => t > *t_min,
                Some(StepAnnotation::PerSample { t_min, .. }) => t > t_min[i],
                None => false,
            };
            let q: Vec<f64> = sources
                .iter()
                .map(|s| match s.quality {
                    Quality::Q => (0..s.len).filter(|&i| above(s, i)).count() as f64,
                    Quality::P => 0.0,
                })
                .collect();
            if q.iter().sum::<f64>() > 0.0 {
                normalise(q)
            } else {
                normalise(
                    sources
                        .iter()
                        .map(|s| (s.quality == Quality::P) as u8 as f64 * s.len as f64)
                        .collect(),
                )
            }
        }
    }
}

#[test]
fn which_data_may_be_used_at_a_step_is_the_recipes_under_any_step_density() {
    let schedule = NoiseSchedule::squaredcos_cap_v2(T);
    let sources = three_sources(&schedule);
    for recipe in every_recipe() {
        let sampler = BatchSampler::new(recipe, sources.clone(), T)
            .unwrap()
            .with_timesteps(LOW_NOISE)
            .unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let watched = [0usize, 3, 9, 40, 95];
        let mut counts = vec![vec![0.0; sources.len()]; watched.len()];
        for _ in 0..300_000 {
            let d = sampler.draw(&mut rng);
            let s = &sources[d.dataset];
            if matches!(recipe, Recipe::Ambient { .. }) {
                assert!(
                    admissible(s, d.index, d.t),
                    "{recipe:?}: {} {}",
                    s.name,
                    d.t
                );
            }
            if let Some(k) = watched.iter().position(|&t| t == d.t) {
                counts[k][d.dataset] += 1.0;
            }
        }
        for (k, &t) in watched.iter().enumerate() {
            let expected = data_at_step(recipe, &sources, t);
            if expected.iter().filter(|&&e| e > 0.0).count() > 1 {
                let p = chi_square_p(&counts[k], &expected);
                assert!(
                    p > 1e-4,
                    "{recipe:?} at t = {t}: {:?} vs {expected:?} (p = {p})",
                    counts[k]
                );
            }
            // Impossible data never appear.
            for (c, e) in counts[k].iter().zip(&expected) {
                assert!(*e > 0.0 || *c == 0.0, "{recipe:?} at t = {t}");
            }
        }
    }
}

#[test]
fn importance_weights_keep_the_expected_loss_of_uniform_steps() {
    let schedule = NoiseSchedule::squaredcos_cap_v2(T);
    let sampler = BatchSampler::new(Recipe::Filter, three_sources(&schedule), T)
        .unwrap()
        .with_timesteps(LOW_NOISE)
        .unwrap();
    // A per-step loss shaped like the measured one: worst at t = 0.
    let loss = |t: usize| 0.06 * (-(t as f64) / 8.0).exp() + 0.01;
    let uniform_mean = (0..T).map(loss).sum::<f64>() / T as f64;
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let n = 400_000;
    let (mut weighted, mut weighted2, mut plain) = (0.0, 0.0, 0.0);
    for _ in 0..n {
        let t = sampler.draw(&mut rng).t;
        let v = LOW_NOISE.loss_weight(t, T) * loss(t);
        weighted += v;
        weighted2 += v * v;
        plain += loss(t);
    }
    let (mean, nf) = (weighted / n as f64, n as f64);
    let se = ((weighted2 / nf - mean * mean) / nf).sqrt();
    assert!(
        (mean - uniform_mean).abs() < 4.0 * se,
        "{mean} vs {uniform_mean} (se {se})"
    );
    // Unweighted, the low-noise draws would move the objective.
    assert!((plain / nf - uniform_mean).abs() > 100.0 * se);
}

#[test]
fn bad_step_densities_are_clear_errors() {
    use ambient_nmp::timesteps::TimestepDensity;
    let schedule = NoiseSchedule::squaredcos_cap_v2(T);
    let make = |d: TimestepDensity| {
        BatchSampler::new(Recipe::Filter, three_sources(&schedule), T)
            .unwrap()
            .with_timesteps(d)
            .unwrap_err()
            .to_string()
    };
    let e = make(TimestepDensity::LowNoise {
        fraction: 1.0,
        below: 10,
    });
    assert!(e.starts_with("timesteps.fraction = 1"), "{e}");
    let e = make(TimestepDensity::LowNoise {
        fraction: 0.5,
        below: 0,
    });
    assert!(e.starts_with("timesteps.below = 0"), "{e}");
    let e = make(TimestepDensity::LowNoise {
        fraction: 0.5,
        below: 101,
    });
    assert!(e.contains("diffusion_steps = 100"), "{e}");
}
