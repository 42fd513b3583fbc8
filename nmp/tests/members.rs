//! Runs trained together as members of one network follow the same runs trained alone:
//! the same losses, weights, EMA weights, optimiser state, samples and checkpoints, to
//! floating-point tolerance, on a small grid of the paper's three recipes (and the
//! Ambient loss), through a checkpoint and resume in the middle.

use ambient_nmp::loss::LossKind;
use ambient_nmp::members::{MemberSampler, MemberTrainer};
use ambient_nmp::recipe::{Quality, Recipe, Source, StepAnnotation, Weighting};
use ambient_nmp::schedule::NoiseSchedule;
use ambient_nmp::train::OptimConfig;
use ambient_nmp::trainer::{TrainConfig, TrainSource, Trainer};
use ambient_nmp::unet::UnetConfig;
use rand::{Rng, SeedableRng};
use tch::{Device, Tensor};

const H: usize = 16;

/// libtorch's generator is process-wide: the tests take turns.
static TORCH: std::sync::Mutex<()> = std::sync::Mutex::new(());
const STEPS: usize = 12;

/// Noisy straight lines between random ends in [0, 1]² (`noise` = 0: exact lines).
fn lines(n: usize, seed: u64, noise: f32) -> Vec<f32> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut plans = Vec::new();
    for _ in 0..n {
        let e: [f32; 4] = std::array::from_fn(|_| rng.gen_range(0.0..1.0));
        for k in 0..H {
            let s = k as f32 / (H - 1) as f32;
            let wobble = if k == 0 || k == H - 1 { 0.0 } else { noise };
            plans.push(e[0] + s * (e[2] - e[0]) + wobble * rng.gen_range(-1.0..1.0));
            plans.push(e[1] + s * (e[3] - e[1]) + wobble * rng.gen_range(-1.0..1.0));
        }
    }
    plans
}

fn source(
    name: &str,
    quality: Quality,
    n: usize,
    annotation: Option<StepAnnotation>,
) -> TrainSource {
    let noise = if quality == Quality::P { 0.0 } else { 0.05 };
    TrainSource {
        source: Source {
            name: name.into(),
            len: n,
            quality,
            weight: 1.0,
            annotation,
        },
        plans: lines(n, if quality == Quality::P { 1 } else { 2 }, noise),
        durations: vec![1.0; n],
        horizon: H,
        dof: 2,
    }
}

/// The grid: filtering on D_p, co-training (on the low-noise step density), Ambient,
/// Ambient with the Ambient loss; each with its own seed and data mix.
fn grid() -> Vec<(TrainConfig, Vec<TrainSource>)> {
    let schedule = NoiseSchedule::squaredcos_cap_v2(100);
    let ann = StepAnnotation::from_sigmas(&schedule, 0.2, 0.0).unwrap();
    let base = TrainConfig {
        model: UnetConfig {
            dof: 2,
            down_dims: vec![16, 32],
            step_embed_dim: 16,
            ..UnetConfig::default()
        },
        optim: OptimConfig {
            lr: 2e-3,
            warmup_steps: 3,
            ..OptimConfig::default()
        },
        batch_size: 16,
        steps: STEPS,
        // What is compared is each network call, member-batched against solo (float32
        // rounding). The default sampler's passes at t = 0 feed an almost untrained
        // network its own output five times, which magnifies that rounding (up to 3.9e-4
        // seen); DDIM-10 on the leading grid keeps it below the 1e-4 asked here.
        sampler: ambient_nmp::sampler::Sampler::ddim(10),
        ..TrainConfig::default()
    };
    let dp = || source("dp", Quality::P, 24, None);
    let dq = || source("dq", Quality::Q, 96, Some(ann.clone()));
    let ambient = Recipe::Ambient {
        weighting: Weighting::Uniform,
    };
    vec![
        (
            TrainConfig {
                recipe: Recipe::Filter,
                seed: 1,
                ..base.clone()
            },
            vec![dp()],
        ),
        (
            // Its steps from the low-noise density: members weight their losses as
            // their solo runs do.
            TrainConfig {
                recipe: Recipe::Cotrain { alpha: 0.3 },
                timesteps: ambient_nmp::timesteps::TimestepDensity::LowNoise {
                    fraction: 0.5,
                    below: 10,
                },
                seed: 2,
                ..base.clone()
            },
            vec![dp(), dq()],
        ),
        (
            // With an acceleration term: members add it as their solo runs do.
            TrainConfig {
                recipe: ambient,
                acceleration: Some(ambient_nmp::loss::AccelerationTerm {
                    weight: 4.0,
                    below: Some(20),
                }),
                seed: 3,
                ..base.clone()
            },
            vec![dp(), dq()],
        ),
        (
            TrainConfig {
                recipe: ambient,
                loss: LossKind::Ambient { buffer: 0.0 },
                seed: 4,
                ..base.clone()
            },
            vec![dp(), dq()],
        ),
    ]
}

fn max_diff(a: &Tensor, b: &Tensor) -> f64 {
    (a - b).abs().max().double_value(&[])
}

/// Every tensor of the two checkpoint files, compared by name.
fn checkpoint_diff(a: &std::path::Path, b: &std::path::Path) -> f64 {
    let mut worst = 0.0f64;
    for file in [
        "model.safetensors",
        "ema.safetensors",
        "optimizer.safetensors",
    ] {
        let x = Tensor::read_safetensors(a.join(file)).unwrap();
        let y = Tensor::read_safetensors(b.join(file)).unwrap();
        assert_eq!(x.len(), y.len(), "{file}");
        for (name, t) in &x {
            let (_, u) = y.iter().find(|(n, _)| n == name).unwrap();
            assert_eq!(t.size(), u.size(), "{file}: {name}");
            let d = max_diff(&t.to_kind(tch::Kind::Double), &u.to_kind(tch::Kind::Double));
            worst = worst.max(d);
        }
    }
    worst
}

#[test]
fn members_follow_their_solo_runs_through_a_checkpoint_and_resume() {
    let _turn = TORCH.lock().unwrap_or_else(|e| e.into_inner());
    tch::set_num_threads(1);
    let dir = tempfile::tempdir().unwrap();
    let grid = grid();
    let k = grid.len();

    // Alone: each run for STEPS steps.
    let mut solo_losses = Vec::new();
    let mut solo = Vec::new();
    for (i, (cfg, sources)) in grid.iter().enumerate() {
        let sources: Vec<TrainSource> = sources.iter().map(clone_source).collect();
        let mut t = Trainer::new(cfg.clone(), sources, Device::Cpu).unwrap();
        solo_losses.push((0..STEPS).map(|_| t.train_step()).collect::<Vec<_>>());
        t.save(&dir.path().join(format!("solo-{i}")), serde_json::json!({}))
            .unwrap();
        solo.push(t);
    }

    // Together: half the steps, a checkpoint of every member, then a resume from those
    // checkpoints for the other half.
    let fresh: Vec<Trainer> = grid
        .iter()
        .map(|(cfg, s)| {
            Trainer::new(
                cfg.clone(),
                s.iter().map(clone_source).collect(),
                Device::Cpu,
            )
        })
        .collect::<Result<_, _>>()
        .unwrap();
    let mut together = MemberTrainer::new(fresh).unwrap();
    let mut losses: Vec<Vec<f64>> = vec![Vec::new(); k];
    for _ in 0..STEPS / 2 {
        for (i, l) in together.train_step().unwrap().into_iter().enumerate() {
            losses[i].push(l);
        }
    }
    let half: Vec<_> = (0..k)
        .map(|i| dir.path().join(format!("half-{i}")))
        .collect();
    for (i, path) in half.iter().enumerate() {
        together
            .run(i)
            .unwrap()
            .save(path, serde_json::json!({}))
            .unwrap();
    }
    drop(together);
    let resumed: Vec<Trainer> = grid
        .iter()
        .zip(&half)
        .map(|((_, s), path)| {
            Trainer::resume(path, s.iter().map(clone_source).collect(), Device::Cpu)
        })
        .collect::<Result<_, _>>()
        .unwrap();
    // Each member's time so far came back with its checkpoint, one share for all.
    let times: Vec<f64> = resumed.iter().map(|r| r.train_time_s.unwrap()).collect();
    assert!(times[0] > 0.0 && times.iter().all(|&t| t == times[0]));
    let mut together = MemberTrainer::new(resumed).unwrap();
    assert_eq!(together.step(), STEPS / 2);
    let clock = std::time::Instant::now();
    while together.step() < STEPS {
        for (i, l) in together.train_step().unwrap().into_iter().enumerate() {
            losses[i].push(l);
        }
    }

    let mut worst = 0.0f64;
    for i in 0..k {
        for (s, (a, b)) in losses[i].iter().zip(&solo_losses[i]).enumerate() {
            worst = worst.max((a - b).abs() / b.abs());
            assert!(
                (a - b).abs() <= 1e-5 * b.abs().max(1e-3),
                "run {i} step {s}: together {a}, alone {b}"
            );
        }
    }
    // The losses differ between runs: the members did not collapse into one.
    assert!((losses[0][STEPS - 1] - losses[1][STEPS - 1]).abs() > 1e-6);

    let second_wall = clock.elapsed().as_secs_f64();
    let runs = together.into_runs().unwrap();
    // The K members' shares of the second half add up to no more than its wall time.
    let added: f64 = runs
        .iter()
        .zip(&times)
        .map(|(r, t)| r.train_time_s.unwrap() - t)
        .sum();
    assert!(
        added > 0.0 && added <= second_wall,
        "the members added {added} s in {second_wall} s"
    );
    for (i, run) in runs.iter().enumerate() {
        assert_eq!(run.step, STEPS);
        let path = dir.path().join(format!("together-{i}"));
        run.save(&path, serde_json::json!({})).unwrap();
        let d = checkpoint_diff(&path, &dir.path().join(format!("solo-{i}")));
        assert!(d < 1e-5, "run {i}: checkpoints differ by {d}");
        // And the samples (EMA weights, DDIM-10) from the same seed.
        let (starts, goals) = ([0.1f32, 0.2, 0.8, 0.3], [0.9f32, 0.7, 0.2, 0.9]);
        let a = run.sample(&starts, &goals, 3, 7).unwrap();
        let b = solo[i].sample(&starts, &goals, 3, 7).unwrap();
        let d = max_diff(&a, &b);
        assert!(d < 1e-4, "run {i}: samples differ by {d}");
        eprintln!(
            "run {i}: checkpoints within {:.1e}, samples within {d:.1e}",
            checkpoint_diff(&path, &dir.path().join(format!("solo-{i}")))
        );
    }
    eprintln!("losses within {worst:.1e} (relative)");

    // Sampled together, each planner's plans are its own, with and without inpainting.
    let mut runs = runs;
    let (starts, goals) = ([0.1f32, 0.2, 0.8, 0.3], [0.9f32, 0.7, 0.2, 0.9]);
    let seeds = [7u64, 8, 9, 10];
    for inpaint in [false, true] {
        for r in &mut runs {
            r.config.inpaint_endpoints = inpaint;
        }
        let together = MemberSampler::new(runs.iter().collect())
            .unwrap()
            .sample(&starts, &goals, 3, &seeds)
            .unwrap();
        for (i, run) in runs.iter().enumerate() {
            let alone = run.sample(&starts, &goals, 3, seeds[i]).unwrap();
            assert_eq!(together[i].size(), alone.size());
            let d = max_diff(&together[i], &alone);
            assert!(
                d < 1e-4,
                "run {i}, inpainting {inpaint}: samples differ by {d}"
            );
        }
    }
    // Different planners' plans differ: each member used its own weights.
    let together = MemberSampler::new(runs.iter().collect())
        .unwrap()
        .sample(&starts, &goals, 3, &[7, 7, 7, 7])
        .unwrap();
    assert!(max_diff(&together[0], &together[1]) > 1e-3);
    // DDPM draws noise at every step: refused.
    runs[0].config.sampler = ambient_nmp::diffusion::Sampler::Ddpm;
    assert!(MemberSampler::new(runs.iter().collect()).is_err());
}

#[test]
fn runs_of_different_shapes_or_steps_are_refused() {
    let _turn = TORCH.lock().unwrap_or_else(|e| e.into_inner());
    tch::set_num_threads(1);
    let grid = grid();
    let make = |cfg: TrainConfig, s: &[TrainSource]| {
        Trainer::new(cfg, s.iter().map(clone_source).collect(), Device::Cpu).unwrap()
    };
    let (cfg, s) = &grid[0];
    let wider = TrainConfig {
        model: UnetConfig {
            down_dims: vec![16, 64],
            ..cfg.model.clone()
        },
        ..cfg.clone()
    };
    let longer = TrainConfig {
        steps: STEPS + 1,
        ..cfg.clone()
    };
    for (other, field) in [(wider, "model"), (longer, "steps")] {
        let err = MemberTrainer::new(vec![make(cfg.clone(), s), make(other, s)])
            .err()
            .expect("refused")
            .to_string();
        assert!(err.contains(field), "{err}");
    }
    let mut ahead = make(cfg.clone(), s);
    ahead.train_step();
    let err = MemberTrainer::new(vec![make(cfg.clone(), s), ahead])
        .err()
        .expect("refused")
        .to_string();
    assert!(err.contains("`step`"), "{err}");
    assert!(MemberTrainer::new(Vec::new()).is_err());
}

fn clone_source(s: &TrainSource) -> TrainSource {
    TrainSource {
        source: s.source.clone(),
        plans: s.plans.clone(),
        durations: s.durations.clone(),
        horizon: s.horizon,
        dof: s.dof,
    }
}
