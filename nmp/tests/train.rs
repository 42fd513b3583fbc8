//! Training end to end on a toy dataset: the loss falls and samples land on the data;
//! checkpoints reload to identical outputs; a resumed run repeats the losses of an
//! uninterrupted one.

use ambient_nmp::recipe::{Quality, Recipe, Source};
use ambient_nmp::train::OptimConfig;
use ambient_nmp::trainer::{TrainConfig, TrainSource, Trainer};
use ambient_nmp::unet::UnetConfig;
use rand::{Rng, SeedableRng};
use tch::Device;

const H: usize = 16;

/// libtorch's generator and thread count are process-wide: tests that depend on them
/// take turns.
static TORCH: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Straight-line plans between random starts and goals in [0, 1]².
fn lines(n: usize, seed: u64) -> (Vec<f32>, Vec<[f32; 4]>) {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut plans = Vec::new();
    let mut ends = Vec::new();
    for _ in 0..n {
        let e: [f32; 4] = std::array::from_fn(|_| rng.gen_range(0.0..1.0));
        for k in 0..H {
            let s = k as f32 / (H - 1) as f32;
            plans.push(e[0] + s * (e[2] - e[0]));
            plans.push(e[1] + s * (e[3] - e[1]));
        }
        ends.push(e);
    }
    (plans, ends)
}

fn config(steps: usize) -> TrainConfig {
    TrainConfig {
        recipe: Recipe::Filter,
        model: UnetConfig {
            dof: 2,
            down_dims: vec![32, 64],
            step_embed_dim: 32,
            ..UnetConfig::default()
        },
        optim: OptimConfig {
            lr: 2e-3,
            warmup_steps: 20,
            ..OptimConfig::default()
        },
        batch_size: 64,
        steps,
        seed: 3,
        ..TrainConfig::default()
    }
}

fn sources(n: usize) -> Vec<TrainSource> {
    let (plans, _) = lines(n, 1);
    vec![TrainSource {
        source: Source {
            name: "toy".into(),
            len: n,
            quality: Quality::P,
            weight: 1.0,
            annotation: None,
        },
        plans,
        durations: vec![1.0; n],
        horizon: H,
        dof: 2,
    }]
}

#[test]
fn training_lowers_the_loss_and_samples_land_on_the_data() {
    let _turn = TORCH.lock().unwrap_or_else(|e| e.into_inner());
    tch::set_num_threads(2);
    let steps = 600;
    let mut t = Trainer::new(config(steps), sources(256), Device::Cpu).unwrap();
    let losses: Vec<f64> = (0..steps).map(|_| t.train_step()).collect();
    let head: f64 = losses[..30].iter().sum::<f64>() / 30.0;
    let tail: f64 = losses[steps - 30..].iter().sum::<f64>() / 30.0;
    assert!(tail < 0.4 * head, "loss {head:.4} -> {tail:.4}");

    // Plans sampled for training queries follow the straight line between the ends.
    let (_, ends) = lines(256, 1);
    let q = &ends[..8];
    let starts: Vec<f32> = q.iter().flat_map(|e| [e[0], e[1]]).collect();
    let goals: Vec<f32> = q.iter().flat_map(|e| [e[2], e[3]]).collect();
    let plans = t.sample(&starts, &goals, 4, 7).unwrap();
    assert_eq!(plans.size(), vec![8, 4, H as i64, 2]);
    let mut err = 0.0;
    for (i, e) in q.iter().enumerate() {
        for j in 0..4 {
            for k in 0..H {
                let s = k as f64 / (H - 1) as f64;
                let want = [
                    e[0] as f64 + s * (e[2] - e[0]) as f64,
                    e[1] as f64 + s * (e[3] - e[1]) as f64,
                ];
                for (d, w) in want.iter().enumerate() {
                    let got = plans.double_value(&[i as i64, j, k as i64, d as i64]);
                    err += (got - w).abs();
                }
            }
        }
    }
    let mean_err = err / (8 * 4 * H * 2) as f64;
    assert!(
        mean_err < 0.08,
        "mean deviation from the data {mean_err:.4} (data span 1.0)"
    );
}

#[test]
fn checkpoints_reload_to_identical_outputs_and_resume_repeats_the_losses() {
    let _turn = TORCH.lock().unwrap_or_else(|e| e.into_inner());
    tch::set_num_threads(1);
    let dir = tempfile::tempdir().unwrap();
    let steps = 24;
    let mut full = Trainer::new(config(steps), sources(64), Device::Cpu).unwrap();
    let expected: Vec<f64> = (0..steps).map(|_| full.train_step()).collect();

    let mut first = Trainer::new(config(steps), sources(64), Device::Cpu).unwrap();
    let head: Vec<f64> = (0..steps / 2).map(|_| first.train_step()).collect();
    assert_eq!(head, expected[..steps / 2]);
    first
        .save(dir.path(), serde_json::json!({ "test": true }))
        .unwrap();

    let starts = [0.1f32, 0.2, 0.7, 0.3];
    let goals = [0.9f32, 0.8, 0.1, 0.6];
    let a = first.sample(&starts, &goals, 3, 11).unwrap();
    let loaded = Trainer::load_for_sampling(dir.path(), Device::Cpu).unwrap();
    let b = loaded.sample(&starts, &goals, 3, 11).unwrap();
    assert_eq!(a.size(), b.size());
    // Bad queries are errors, not panics inside libtorch.
    for (s, g, n, want) in [
        (
            &starts[..3],
            &goals[..3],
            1,
            "3 start values: not a whole number",
        ),
        (
            &starts[..],
            &goals[..2],
            1,
            "4 start values but 2 goal values",
        ),
        (&starts[..], &goals[..], 0, "n = 0"),
        (
            &[0.1f32, f32::NAN][..],
            &goals[..2],
            1,
            "query 0 start[1] = NaN: not finite",
        ),
        (&[][..], &[][..], 1, "0 start values"),
    ] {
        let e = loaded.sample(s, g, n, 1).unwrap_err().to_string();
        assert!(e.contains(want), "{e}");
    }
    assert_eq!(
        (&a - &b).abs().max().double_value(&[]),
        0.0,
        "identical outputs after reload"
    );

    // The training time so far travels with the checkpoint, so a resumed run adds to it.
    let first_time = first.train_time_s.expect("a fresh run records its time");
    assert!(first_time > 0.0);
    let mut resumed = Trainer::resume(dir.path(), sources(64), Device::Cpu).unwrap();
    assert_eq!(resumed.step, steps / 2);
    assert_eq!(resumed.train_time_s, Some(first_time));
    let clock = std::time::Instant::now();
    let tail: Vec<f64> = (steps / 2..steps).map(|_| resumed.train_step()).collect();
    let second_wall = clock.elapsed().as_secs_f64();
    assert_eq!(
        tail,
        expected[steps / 2..],
        "resumed run continues the same loss sequence"
    );
    let total = resumed.train_time_s.unwrap();
    assert!(
        total > first_time && total - first_time <= second_wall,
        "after the resume {total} s: the first session's {first_time} s plus at most this \
         session's {second_wall} s"
    );

    let meta = Trainer::read_meta(dir.path()).unwrap();
    assert_eq!(meta.step, steps / 2);
    assert_eq!(meta.train_time_s, Some(first_time));
    assert_eq!(meta.provenance["test"], true);

    // A checkpoint from before the record resumes with its time unknown, and stays so.
    let path = dir.path().join("checkpoint.json");
    let mut json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    json.as_object_mut().unwrap().remove("train_time_s");
    std::fs::write(&path, json.to_string()).unwrap();
    let mut legacy = Trainer::resume(dir.path(), sources(64), Device::Cpu).unwrap();
    legacy.train_step();
    assert_eq!(legacy.train_time_s, None);
}

#[test]
fn a_missing_checkpoint_is_a_clear_error() {
    let e = Trainer::load_for_sampling("/nonexistent/ckpt".as_ref(), Device::Cpu)
        .err()
        .unwrap();
    assert!(
        e.to_string().contains("/nonexistent/ckpt/checkpoint.json"),
        "{e}"
    );
}

#[test]
fn ambient_batches_regress_to_the_posterior_mean_of_a_point_mass() {
    use ambient_nmp::diffusion::{Diffusion, Prediction};
    use ambient_nmp::loss::LossKind;
    use ambient_nmp::recipe::Draw;
    use ambient_nmp::schedule::NoiseSchedule;
    use ambient_nmp::train::{make_batch, PlanBank, PlanTensors};
    use tch::{Kind, Tensor};
    let _turn = TORCH.lock().unwrap_or_else(|e| e.into_inner());
    // One plan x0 (a point mass): E[X0 | x_t] = x0 and E[Z | x_t] = (x_t − a x0) / σ_t.
    let x0 = Tensor::from_slice(&[0.3f32, -0.5, 0.8, 0.1]).view([1, 1, 4]);
    let bank = PlanBank::new(vec![PlanTensors {
        plans: x0.shallow_clone(),
        cond: Tensor::zeros([1, 2], (Kind::Float, Device::Cpu)),
    }]);
    let (t, t_min) = (40usize, 15usize);
    let draws: Vec<Draw> = (0..20_000)
        .map(|_| Draw {
            dataset: 0,
            index: 0,
            t,
            t_min: Some(t_min),
        })
        .collect();
    for prediction in [Prediction::Sample, Prediction::Epsilon, Prediction::V] {
        let d = Diffusion {
            schedule: NoiseSchedule::squaredcos_cap_v2(100),
            prediction,
            clip_sample: false,
        };
        let (x_t, _, _, target) = make_batch(
            &draws,
            &bank,
            &d,
            LossKind::Ambient { buffer: 1e9 },
            Device::Cpu,
        );
        let (a, s) = (d.schedule.alpha_bar(t).sqrt(), d.schedule.sigma(t));
        let expect = match prediction {
            Prediction::Sample => x0.expand_as(&x_t),
            Prediction::Epsilon => (&x_t - &x0 * a) / s,
            Prediction::V => (&x_t * a - &x0) / s,
        };
        // The residual target − E[target | x_t] has mean zero and no correlation with x_t.
        let r = &target - &expect;
        let mean = r.mean(Kind::Double).abs().double_value(&[]);
        let xc = &x_t - x_t.mean_dim(0, true, Kind::Float);
        let corr = (&r * &xc).mean(Kind::Double).double_value(&[])
            / (xc.square().mean(Kind::Double).double_value(&[])
                * r.square().mean(Kind::Double).double_value(&[]))
            .sqrt();
        assert!(
            mean < 0.05 && corr.abs() < 0.02,
            "{prediction:?}: residual mean {mean}, corr {corr}"
        );
    }
}

#[test]
fn a_kill_during_the_checkpoint_swap_leaves_the_previous_checkpoint() {
    let _turn = TORCH.lock().unwrap_or_else(|e| e.into_inner());
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("checkpoint");
    let mut t = Trainer::new(config(4), sources(16), Device::Cpu).unwrap();
    t.train_step();
    t.save(&dir, serde_json::Value::Null).unwrap();
    t.train_step();
    t.save(&dir, serde_json::Value::Null).unwrap();
    assert!(
        !tmp.path().join("checkpoint.old").exists() && !tmp.path().join("checkpoint.tmp").exists()
    );
    // The state a kill leaves after `save` moved the current checkpoint aside but
    // before the new one took its place.
    std::fs::rename(&dir, tmp.path().join("checkpoint.old")).unwrap();
    std::fs::create_dir_all(tmp.path().join("checkpoint.tmp")).unwrap();
    let back = Trainer::resume(&dir, sources(16), Device::Cpu).unwrap();
    assert_eq!(back.step, 2);
    assert_eq!(Trainer::read_meta(&dir).unwrap().step, 2);
}

#[test]
fn the_acceleration_term_is_checked_trained_with_and_recorded() {
    use ambient_nmp::loss::AccelerationTerm;
    let _turn = TORCH.lock().unwrap_or_else(|e| e.into_inner());
    let with = |weight, below| TrainConfig {
        acceleration: Some(AccelerationTerm { weight, below }),
        ..config(10)
    };
    for (bad, field) in [
        (with(-1.0, None), "acceleration.weight = -1"),
        (with(f64::NAN, None), "acceleration.weight = NaN"),
        (with(1.0, Some(0)), "acceleration.below = 0"),
    ] {
        let e = Trainer::new(bad, sources(64), Device::Cpu)
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains(field), "{e}");
    }
    // The same first batch: the term raises the loss (an untrained network's error is
    // rough) on every step, and below a step only where the batch has such steps.
    let first_loss = |config: TrainConfig| {
        Trainer::new(config, sources(64), Device::Cpu)
            .unwrap()
            .train_step()
    };
    let plain = first_loss(config(10));
    let everywhere = first_loss(with(10.0, None));
    let low = first_loss(with(10.0, Some(10)));
    assert!(everywhere > 1.5 * plain, "{everywhere} vs {plain}");
    assert!(
        plain < low && low < everywhere,
        "{plain} < {low} < {everywhere}"
    );
    let weighted_config = with(10.0, Some(10));
    let mut t = Trainer::new(weighted_config.clone(), sources(64), Device::Cpu).unwrap();
    t.train_step();
    let dir = tempfile::tempdir().unwrap();
    t.save(dir.path(), serde_json::json!({ "test": true }))
        .unwrap();
    let back = Trainer::resume(dir.path(), sources(64), Device::Cpu).unwrap();
    assert_eq!(back.config, weighted_config);
}

#[test]
fn the_spline_projection_is_checked_applied_when_sampling_and_recorded() {
    use ambient_nmp::policy::{ChunkSpec, Policy};
    use ambient_nmp::spline_projection::SplineProjection;
    let _turn = TORCH.lock().unwrap_or_else(|e| e.into_inner());
    let with = |k| TrainConfig {
        spline_projection: Some(SplineProjection::new(k)),
        ..config(2)
    };
    let e = Trainer::new(with(3), sources(64), Device::Cpu)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("spline_projection.control_points = 3"), "{e}");
    let chunked = TrainConfig {
        policy: Policy::Chunk(ChunkSpec {
            action_steps: 8,
            execute_steps: 4,
            ..ChunkSpec::default()
        }),
        ..with(6)
    };
    let e = Trainer::new(chunked, sources(64), Device::Cpu)
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("spline_projection") && e.contains("chunk policy"),
        "{e}"
    );
    // The same network and seed: projected plans are the raw plans projected.
    let mut t = Trainer::new(config(2), sources(64), Device::Cpu).unwrap();
    t.train_step();
    let (starts, goals) = ([0.1f32, 0.2, 0.7, 0.3], [0.9f32, 0.8, 0.2, 0.6]);
    let raw = t.sample(&starts, &goals, 2, 7).unwrap();
    let e = t.set_spline_projection(17).unwrap_err().to_string();
    assert!(
        e.contains("control_points = 17") && e.contains("16 waypoints"),
        "{e}"
    );
    t.set_spline_projection(6).unwrap();
    let projected = t.sample(&starts, &goals, 2, 7).unwrap();
    let p = SplineProjection::new(6).matrix(H).unwrap();
    let raw = Vec::<f32>::try_from(raw.flatten(0, -1)).unwrap();
    let got = Vec::<f32>::try_from(projected.flatten(0, -1)).unwrap();
    for (r, g) in raw.chunks(H * 2).zip(got.chunks(H * 2)) {
        let r: Vec<f64> = r.iter().map(|&v| v as f64).collect();
        let want = ambient_nmp::spline_projection::project_plan(&p, &r, 2);
        for (a, b) in want.iter().zip(g) {
            assert!((a - *b as f64).abs() < 1e-5, "{a} vs {b}");
        }
    }
    // Recorded in the checkpoint only when on.
    let dir = tempfile::tempdir().unwrap();
    t.save(dir.path(), serde_json::json!({ "test": true }))
        .unwrap();
    let back = Trainer::resume(dir.path(), sources(64), Device::Cpu).unwrap();
    assert_eq!(
        back.config.spline_projection,
        Some(SplineProjection::new(6))
    );
    let text = serde_json::to_string(&config(2)).unwrap();
    assert!(!text.contains("spline_projection"), "{text}");
}
