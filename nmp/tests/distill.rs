//! Distillation against a closed form and across a kill: a one-call student of an exact
//! teacher (Gaussian data, whose probability-flow map from noise to sample is known)
//! reproduces the teacher's samples, and a distillation stopped at a checkpoint and
//! resumed ends at the very weights of an uninterrupted one.

use ambient_nmp::diffusion::Prediction;
use ambient_nmp::diffusion::Sampler;
use ambient_nmp::distill::{DistillConfig, Distillation, Distiller, StudentInit, TeacherPairs};
use ambient_nmp::recipe::{Quality, Source};
use ambient_nmp::trainer::{TrainConfig, TrainSource, Trainer, Weights};
use ambient_nmp::unet::UnetConfig;
use tch::{Device, Kind, Tensor};

mod common;
use common::Gaussian;

/// libtorch's generator is process-wide and tests run on parallel threads.
static TORCH_RNG: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn rng_lock() -> std::sync::MutexGuard<'static, ()> {
    TORCH_RNG.lock().unwrap_or_else(|e| e.into_inner())
}

const DOF: usize = 3;
const HORIZON: usize = 4;

/// A small v-prediction planner on dof 3, horizon 4, whose data span [−1, 1] in every
/// coordinate (so the normaliser is the identity).
fn planner(seed: u64) -> Trainer {
    let plans: Vec<f32> = (0..2 * HORIZON * DOF)
        .map(|i| if i % 2 == 0 { -1.0 } else { 1.0 })
        .collect();
    let source = TrainSource {
        source: Source {
            name: "corners".into(),
            len: 2,
            quality: Quality::P,
            weight: 1.0,
            annotation: None,
        },
        plans,
        durations: vec![1.0; 2],
        horizon: HORIZON,
        dof: DOF,
    };
    let config = TrainConfig {
        prediction: Prediction::V,
        clip_sample: false,
        model: UnetConfig {
            dof: DOF as i64,
            down_dims: vec![32, 64],
            step_embed_dim: 16,
            n_groups: 8,
            ..UnetConfig::default()
        },
        seed,
        ..TrainConfig::default()
    };
    Trainer::new(config, vec![source], Device::Cpu).expect("a valid planner")
}

/// `n` pairs of the exact teacher: every waypoint of a plan an independent draw of the
/// 3-D Gaussian, the teacher's plan the probability-flow ODE's endpoint from the noise
/// (in the Gaussian's eigenbasis, the monotone map between N(a m, a² S + σ² I) and
/// N(m, S)), under zero conditions.
fn exact_pairs(n: i64, seed: i64) -> (TeacherPairs, f64) {
    let g = Gaussian::new();
    let abar = ambient_nmp::schedule::NoiseSchedule::squaredcos_cap_v2(100).alpha_bar(99);
    tch::manual_seed(seed);
    let noise = Tensor::randn([n, DOF as i64, HORIZON as i64], (Kind::Double, Device::Cpu));
    let (values, vectors) = g.s.linalg_eigh("L");
    let scale = (&values / (&values * abar + (1.0 - abar))).sqrt();
    let map = vectors.matmul(&scale.diag(0)).matmul(&vectors.tr());
    // [N, H, dof] rows through the map, back to [N, dof, H].
    let rows = noise.permute([0, 2, 1]);
    let plans = (&g.m + (rows - &g.m * abar.sqrt()).matmul(&map.tr())).permute([0, 2, 1]);
    let spread = (&plans - plans.mean_dim(0, true, Kind::Double))
        .square()
        .mean(Kind::Double)
        .sqrt()
        .double_value(&[]);
    let pairs = TeacherPairs {
        cond: Tensor::zeros([n, 2 * DOF as i64], (Kind::Float, Device::Cpu)),
        noise: noise.to_kind(Kind::Float),
        plans: plans.to_kind(Kind::Float),
    };
    (pairs, spread)
}

/// RMS distance of the student's one-call plans from the exact teacher's on `pairs`.
fn student_error(student: &Trainer, pairs: &TeacherPairs) -> f64 {
    let got = student.sample_conditioned(
        &pairs.cond,
        pairs.noise.copy(),
        student.config.sampler,
        Weights::Ema,
    );
    (got - &pairs.plans)
        .square()
        .mean(Kind::Double)
        .sqrt()
        .double_value(&[])
}

#[test]
fn a_one_call_student_of_an_exact_teacher_reproduces_its_samples() {
    let _rng = rng_lock();
    let (train, _) = exact_pairs(4096, 1);
    let (held_out, spread) = exact_pairs(1024, 2);
    let settings = DistillConfig {
        calls: 1,
        steps: 400,
        batch_size: 64,
        pairs: 4096,
        lr: 3e-3,
        warmup_steps: 50,
        seed: 0,
        acceleration_weight: 0.0,
        model: None,
        student_init: StudentInit::Fresh,
    };
    let mut d = Distiller::new(planner(0), settings, train, None).expect("distiller");
    let before = student_error(d.student(), &held_out);
    while !d.finished() {
        d.step();
    }
    let after = student_error(d.student(), &held_out);
    eprintln!("student error {after:.4} (before {before:.4}), spread {spread:.4}");
    assert_eq!(d.student().config.sampler.calls(100), 1);
    // The exact map is affine in the noise; in 400 steps the U-Net learns it to within
    // 0.15 of the samples' spread (~0.38 per coordinate) on noise it never saw
    // (measured here: 0.095 of it; 0.07 after 600 steps at batch 128). The untrained
    // network, like any one-call estimate at t = T − 1 of a plain denoiser, misses by
    // about the spread itself or more.
    assert!(
        after < 0.15 * spread,
        "student error {after:.4} against spread {spread:.4} (before: {before:.4})"
    );
    assert!(
        before > 0.5 * spread,
        "before {before:.4}, spread {spread:.4}"
    );
}

#[test]
fn a_distillation_resumed_after_a_stop_ends_at_the_uninterrupted_weights() {
    let _rng = rng_lock();
    let settings = DistillConfig {
        steps: 6,
        batch_size: 8,
        pairs: 64,
        warmup_steps: 2,
        ..DistillConfig::default()
    };
    let dir = tempfile::tempdir().expect("temp dir");
    let run = |stop_at: Option<usize>| -> Trainer {
        let (pairs, _) = exact_pairs(64, 3);
        let record = Distillation {
            teacher: "exact Gaussian".into(),
            teacher_step: 0,
            teacher_sampler: Sampler::default(),
            config: settings.clone(),
            conditions: serde_json::json!({ "kind": "zeros" }),
        };
        let mut d =
            Distiller::new(planner(7), settings.clone(), pairs, Some(record)).expect("distiller");
        if let Some(stop) = stop_at {
            while d.student().step < stop {
                d.step();
            }
            d.save(&dir.path().join("ckpt"), serde_json::json!({}))
                .expect("save");
            drop(d);
            let (pairs, _) = exact_pairs(64, 3);
            d = Distiller::resume(&dir.path().join("ckpt"), pairs, Device::Cpu).expect("resume");
        }
        while !d.finished() {
            d.step();
        }
        d.into_student()
    };
    let whole = run(None);
    let resumed = run(Some(3));
    assert_eq!(resumed.step, 6);
    let weights = |t: &Trainer| {
        let probe = exact_pairs(16, 9).0;
        (
            t.sample_conditioned(
                &probe.cond,
                probe.noise.copy(),
                t.config.sampler,
                Weights::Ema,
            ),
            t.sample_conditioned(
                &probe.cond,
                probe.noise.copy(),
                t.config.sampler,
                Weights::Training,
            )
            .detach(),
        )
    };
    let (a, b) = (weights(&whole), weights(&resumed));
    assert!(a.0.equal(&b.0), "EMA weights differ after resuming");
    assert!(a.1.equal(&b.1), "training weights differ after resuming");
}

/// The EMA weights a checkpoint folder holds, by parameter name.
fn ema_weights(dir: &std::path::Path) -> std::collections::HashMap<String, Tensor> {
    Tensor::read_safetensors(dir.join("ema.safetensors"))
        .expect("ema.safetensors")
        .into_iter()
        .collect()
}

#[test]
fn a_narrow_student_starts_from_every_other_channel_of_its_teacher() {
    let _rng = rng_lock();
    let dir = tempfile::tempdir().expect("temp dir");
    let teacher = planner(0);
    teacher
        .save(&dir.path().join("teacher"), serde_json::json!({}))
        .unwrap();
    let teacher_weights = ema_weights(&dir.path().join("teacher"));
    let thin = UnetConfig {
        down_dims: vec![16, 32],
        ..teacher.config.model.clone()
    };
    let settings = |init| DistillConfig {
        steps: 1,
        batch_size: 4,
        pairs: 16,
        model: Some(thin.clone()),
        student_init: init,
        ..DistillConfig::default()
    };
    let mut students = Vec::new();
    for (init, name) in [
        (StudentInit::TeacherChannels, "channels"),
        (StudentInit::Fresh, "fresh"),
    ] {
        let d = Distiller::new(planner(0), settings(init), exact_pairs(16, 5).0, None).unwrap();
        d.save(&dir.path().join(name), serde_json::json!({}))
            .unwrap();
        students.push(ema_weights(&dir.path().join(name)));
    }
    // What the narrowing gives from the teacher's EMA weights, into student-shaped tensors.
    let expected: std::collections::HashMap<String, Tensor> = students[0]
        .iter()
        .map(|(k, v)| (k.clone(), v.zeros_like()))
        .collect();
    ambient_nmp::narrow::narrow_into(&teacher_weights, &expected, &teacher.config.model, &thin)
        .unwrap();
    let off = |w: &std::collections::HashMap<String, Tensor>| {
        expected
            .iter()
            .map(|(k, v)| f64::try_from((&w[k] - v).abs().max()).unwrap())
            .fold(0.0, f64::max)
    };
    assert!(
        off(&students[0]) == 0.0,
        "the narrowed start differs by {}",
        off(&students[0])
    );
    assert!(
        off(&students[1]) > 0.01,
        "a fresh start is not the teacher's channels"
    );
    // Without a narrower model there are no channels to choose.
    let e = Distiller::new(
        planner(0),
        DistillConfig {
            model: None,
            ..settings(StudentInit::TeacherChannels)
        },
        exact_pairs(16, 5).0,
        None,
    )
    .err()
    .expect("refused");
    assert!(
        e.to_string().contains("student_init = teacher_channels"),
        "{e}"
    );
}
