//! Distillation against a closed form and across a kill: a one-call student of an exact
//! teacher (Gaussian data, whose probability-flow map from noise to sample is known)
//! reproduces the teacher's samples, and a distillation stopped at a checkpoint and
//! resumed ends at the very weights of an uninterrupted one.

use ambient_nmp::diffusion::Prediction;
use ambient_nmp::diffusion::Sampler;
use ambient_nmp::distill::{
    noise_restriction, DistillConfig, Distillation, Distiller, StudentInit, TeacherPairs,
};
use ambient_nmp::recipe::{Quality, Source};
use ambient_nmp::spline_projection::SplineProjection;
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
        student_horizon: None,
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

/// A full-plan planner of 32 waypoints in the plane, endpoints inpainted, its plans
/// projected onto a cubic B-spline of 6 control points when `projected`.
fn spline_teacher(projected: bool) -> Trainer {
    const H: usize = 32;
    let plans: Vec<f32> = (0..4)
        .flat_map(|n| {
            (0..H).flat_map(move |i| {
                let s = i as f32 / (H - 1) as f32;
                [-1.0 + 2.0 * s, (n as f32 - 1.5) / 1.5 * (1.0 - 2.0 * s)]
            })
        })
        .collect();
    let source = TrainSource {
        source: Source {
            name: "lines".into(),
            len: 4,
            quality: Quality::P,
            weight: 1.0,
            annotation: None,
        },
        plans,
        durations: vec![1.0; 4],
        horizon: H,
        dof: 2,
    };
    let config = TrainConfig {
        prediction: Prediction::V,
        inpaint_endpoints: true,
        spline_projection: projected.then(|| SplineProjection::new(6)),
        model: UnetConfig {
            dof: 2,
            down_dims: vec![16, 32],
            step_embed_dim: 16,
            n_groups: 8,
            ..UnetConfig::default()
        },
        ..TrainConfig::default()
    };
    Trainer::new(config, vec![source], Device::Cpu).expect("a valid planner")
}

#[test]
fn a_shorter_student_learns_projected_plans_and_returns_its_teachers_length() {
    let _rng = rng_lock();
    let (h_teacher, h) = (32_i64, 8_usize);
    let teacher = spline_teacher(true);
    let (starts, goals): (Vec<f32>, Vec<f32>) = (
        (0..32).map(|i| (i as f32 * 0.37).sin()).collect(),
        (0..32).map(|i| (i as f32 * 0.61).cos()).collect(),
    );
    let cond = teacher.query_conditions(&starts, &goals).unwrap();
    let pairs =
        TeacherPairs::generate(&teacher, &cond, teacher.config.sampler, 0, 8, &mut |_| {}).unwrap();
    // What the student learns, read out at the teacher's length again, is the teacher's
    // plan projected: nothing of the plan is lost but what the projection removes anyway.
    let short = pairs.resampled(h, SplineProjection::new(6)).unwrap();
    assert_eq!(short.plans.size(), [16, 2, h as i64]);
    let back = SplineProjection {
        waypoints: Some(h_teacher as usize),
        ..SplineProjection::new(6)
    };
    let along = |p: &Tensor| p.transpose(1, 2);
    let read_out = back.apply(&along(&short.plans)).unwrap();
    let projected = SplineProjection::new(6)
        .apply(&along(&pairs.plans))
        .unwrap();
    let off = f64::try_from((read_out - projected).abs().max()).unwrap();
    assert!(
        off < 1e-4,
        "read back {off} from the teacher's projected plans"
    );
    // The student's noise is the teacher's through the orthonormal restriction.
    let a = noise_restriction(h, h_teacher as usize).unwrap();
    let a = Tensor::from_slice(&a)
        .reshape([h as i64, h_teacher])
        .to_kind(Kind::Float);
    let want = pairs.noise.matmul(&a.tr());
    assert!(f64::try_from((&short.noise - want).abs().max()).unwrap() < 1e-5);

    let settings = DistillConfig {
        steps: 2,
        batch_size: 4,
        pairs: 16,
        student_horizon: Some(h),
        ..DistillConfig::default()
    };
    let record = Distillation {
        teacher: "spline teacher".into(),
        teacher_step: 0,
        teacher_sampler: teacher.config.sampler,
        config: settings.clone(),
        conditions: serde_json::json!({ "kind": "fixed" }),
    };
    let mut d = Distiller::new(teacher, settings.clone(), pairs, Some(record)).unwrap();
    assert!(d.step().is_finite());
    let s = d.student();
    assert_eq!((s.horizon, s.plan_horizon()), (h, h_teacher as usize));
    let plans = s.sample(&starts[..4], &goals[..4], 3, 0).unwrap();
    assert_eq!(plans.size(), [2, 3, h_teacher, 2]);
    // Inpainted and pinned: every plan starts and ends on its query.
    let first = Vec::<f32>::try_from(plans.select(2, 0).flatten(0, -1)).unwrap();
    let last = Vec::<f32>::try_from(plans.select(2, h_teacher - 1).flatten(0, -1)).unwrap();
    for (q, i) in (0..2).flat_map(|q| (0..3).map(move |i| (q, i))) {
        for j in 0..2 {
            let (f, l) = (first[(q * 3 + i) * 2 + j], last[(q * 3 + i) * 2 + j]);
            assert!(
                (f - starts[q * 2 + j]).abs() < 1e-4,
                "start {f} of query {q}"
            );
            assert!((l - goals[q * 2 + j]).abs() < 1e-4, "goal {l} of query {q}");
        }
    }
    // The checkpoint keeps both lengths; a resume resamples the teacher's pairs again.
    let dir = tempfile::tempdir().unwrap();
    d.save(&dir.path().join("student"), serde_json::json!({}))
        .unwrap();
    let mut loaded = Trainer::load_for_sampling(&dir.path().join("student"), Device::Cpu).unwrap();
    assert_eq!(
        (loaded.horizon, loaded.plan_horizon()),
        (h, h_teacher as usize)
    );
    let e = loaded.set_spline_projection(0).unwrap_err().to_string();
    assert!(e.contains("cannot be turned off"), "{e}");
    loaded.set_spline_projection(5).unwrap();
    assert_eq!(loaded.plan_horizon(), h_teacher as usize);
    let again = TeacherPairs::generate(
        &spline_teacher(true),
        &cond,
        Sampler::default(),
        0,
        8,
        &mut |_| {},
    )
    .unwrap();
    let mut resumed = Distiller::resume(&dir.path().join("student"), again, Device::Cpu).unwrap();
    assert!(resumed.step().is_finite());
    assert_eq!(resumed.student().step, 2);
}

#[test]
fn a_shorter_student_is_refused_what_it_cannot_be() {
    let _rng = rng_lock();
    let cond = Tensor::zeros([8, 4], (Kind::Float, Device::Cpu));
    let attempt = |projected: bool, h: usize| {
        let teacher = spline_teacher(projected);
        let pairs =
            TeacherPairs::generate(&teacher, &cond, teacher.config.sampler, 0, 8, &mut |_| {})
                .unwrap();
        let settings = DistillConfig {
            steps: 1,
            batch_size: 4,
            pairs: 8,
            student_horizon: Some(h),
            ..DistillConfig::default()
        };
        Distiller::new(teacher, settings, pairs, None)
            .err()
            .expect("refused")
            .to_string()
    };
    let e = attempt(false, 8);
    assert!(
        e.contains("student_horizon = 8") && e.contains("no spline_projection"),
        "{e}"
    );
    let e = attempt(true, 9);
    assert!(
        e.contains("student_horizon = 9") && e.contains("divisible by 2"),
        "{e}"
    );
    let e = attempt(true, 4);
    assert!(
        e.contains("control_points = 6") && e.contains("4 waypoints"),
        "{e}"
    );
    let e = DistillConfig {
        student_horizon: Some(3),
        ..DistillConfig::default()
    }
    .check()
    .unwrap_err();
    assert!(e.contains("student_horizon = 3"), "{e}");
}
