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
