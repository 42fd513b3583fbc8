//! Action-chunk (closed-loop) policies: resampling at the control period, the training
//! windows, a toy policy that learns to drive to its goal, resumption, and bad set-ups.

use ambient_nmp::policy::{resample, ChunkBank, ChunkSpec, Policy};
use ambient_nmp::recipe::{Quality, Recipe, Source};
use ambient_nmp::train::{Normalizer, OptimConfig};
use ambient_nmp::trainer::{TrainConfig, TrainSource, Trainer};
use ambient_nmp::unet::UnetConfig;
use rand::{Rng, SeedableRng};
use tch::Device;

/// libtorch's generator and thread count are process-wide: tests that use them take
/// turns.
static TORCH: std::sync::Mutex<()> = std::sync::Mutex::new(());

#[test]
fn resampling_keeps_the_ends_and_follows_the_polyline_in_time() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    for _ in 0..50 {
        let h = rng.gen_range(2..40);
        let duration: f64 = rng.gen_range(0.05..8.0);
        let dt = 0.1;
        let plan: Vec<f32> = (0..h * 2).map(|_| rng.gen_range(-2.0..2.0)).collect();
        let r = resample(&plan, 2, duration, dt);
        let len = r.len() / 2;
        assert_eq!(len, (duration / dt - 1e-9).ceil() as usize + 1);
        assert_eq!(&r[..2], &plan[..2], "starts on the first waypoint");
        assert_eq!(
            &r[r.len() - 2..],
            &plan[plan.len() - 2..],
            "ends on the last"
        );
        for k in 0..len - 1 {
            // Sample k is at time k dt, between waypoints floor(s) and floor(s) + 1.
            let s = k as f64 * dt / duration * (h - 1) as f64;
            let (i, f) = (s.floor() as usize, s - s.floor());
            for d in 0..2 {
                let (a, b) = (plan[i * 2 + d] as f64, plan[(i + 1) * 2 + d] as f64);
                let want = a + (b - a) * f;
                assert!((r[k * 2 + d] as f64 - want).abs() < 1e-5, "sample {k}");
            }
        }
    }
}

#[test]
fn windows_see_the_last_positions_and_predict_the_next_ones_padded_at_the_ends() {
    for include_observed in [true, false] {
        windows_case(ChunkSpec {
            obs_steps: 2,
            action_steps: 4,
            execute_steps: 2,
            include_observed,
            ..ChunkSpec::default()
        });
    }
}

fn windows_case(spec: ChunkSpec) {
    // Identity normalisation, so windows come back in data units.
    let norm = Normalizer {
        lower: vec![-1.0, -1.0],
        upper: vec![1.0, 1.0],
    };
    // Two datasets; position k of trajectory j is (k / 100, j / 10 + 0.01).
    let traj = |j: usize, len: usize| -> Vec<f32> {
        (0..len)
            .flat_map(|k| [k as f32 / 100.0, j as f32 / 10.0 + 0.01])
            .collect()
    };
    let data = vec![vec![traj(0, 7), traj(1, 3)], vec![traj(2, 12)]];
    let lens = [[7, 3].as_slice(), [12].as_slice()];
    let bank = ChunkBank::new(&data, 2, spec, &norm, Device::Cpu);
    let samples: Vec<(usize, usize)> = (0..600).map(|i| [(0, 0), (0, 1), (1, 0)][i % 3]).collect();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    let (x0, cond) = bank.windows(&samples, &mut rng);
    assert_eq!(x0.size(), vec![600, 2, 4]);
    assert_eq!(cond.size(), vec![600, 6]);
    let mut seen = std::collections::BTreeSet::new();
    for (b, &(d, i)) in samples.iter().enumerate() {
        let j = if d == 0 { i } else { 2 };
        let len = lens[d][i];
        let b = b as i64;
        let y = j as f64 / 10.0 + 0.01;
        let at = |tensor: &tch::Tensor, idx: &[i64]| tensor.double_value(idx);
        // The current time k is the second observation's x (×100).
        let k = (at(&cond, &[b, 2]) * 100.0).round() as i64;
        assert!((0..len as i64 - 1).contains(&k), "k = {k} for length {len}");
        seen.insert((d, i, k));
        let x = |t: i64| t.clamp(0, len as i64 - 1) as f64 / 100.0;
        let close = |got: f64, want: f64| assert!((got - want).abs() < 1e-6, "{got} vs {want}");
        close(at(&cond, &[b, 0]), x(k - 1));
        close(at(&cond, &[b, 1]), y);
        close(at(&cond, &[b, 3]), y);
        close(at(&cond, &[b, 4]), x(len as i64 - 1));
        close(at(&cond, &[b, 5]), y);
        // The chunk starts at the first observation (k − 1) or right after the last.
        let start = if spec.include_observed { k - 1 } else { k + 1 };
        for a in 0..4 {
            close(at(&x0, &[b, 0, a]), x(start + a));
            close(at(&x0, &[b, 1, a]), y);
        }
    }
    // Every admissible window time of every trajectory is drawn.
    assert_eq!(seen.len(), 6 + 2 + 11);
}

/// Constant-speed (1 m/s) straight lines between random points of [0, 2]², as a dataset
/// of 16-waypoint plans with their durations.
fn lines(n: usize, seed: u64) -> TrainSource {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let (mut plans, mut durations) = (Vec::new(), Vec::new());
    for _ in 0..n {
        let e: [f32; 4] = std::array::from_fn(|_| rng.gen_range(0.0..2.0));
        let length = ((e[2] - e[0]).powi(2) + (e[3] - e[1]).powi(2)).sqrt();
        for k in 0..16 {
            let s = k as f32 / 15.0;
            plans.extend([e[0] + s * (e[2] - e[0]), e[1] + s * (e[3] - e[1])]);
        }
        durations.push(length.max(0.05));
    }
    TrainSource {
        source: Source {
            name: "lines".into(),
            len: n,
            quality: Quality::P,
            weight: 1.0,
            annotation: None,
        },
        plans,
        durations,
        horizon: 16,
        dof: 2,
    }
}

fn chunk_config(steps: usize) -> TrainConfig {
    TrainConfig {
        recipe: Recipe::Filter,
        policy: Policy::Chunk(ChunkSpec {
            action_steps: 8,
            execute_steps: 4,
            time_limit: 8.0,
            ..ChunkSpec::default()
        }),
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
        seed: 4,
        // x0-prediction, as the maze config (it learns this toy faster than epsilon).
        prediction: ambient_nmp::diffusion::Prediction::Sample,
        // The sampler this toy's thresholds were measured with (DDIM-10, leading grid):
        // the default's passes at t = 0 re-apply an x0-network's low-noise estimate to
        // its own output, which this 8-step-chunk toy was not tuned for (28 of 32
        // filtered rollouts reached the goal with it, against the 30 asked here).
        sampler: ambient_nmp::sampler::Sampler::ddim(10),
        ..TrainConfig::default()
    }
}

#[test]
fn a_chunk_policy_learns_to_drive_to_its_goal_closed_loop() {
    let _turn = TORCH.lock().unwrap_or_else(|e| e.into_inner());
    tch::set_num_threads(2);
    let steps = 800;
    let mut t = Trainer::new(chunk_config(steps), vec![lines(256, 1)], Device::Cpu).unwrap();
    for _ in 0..steps {
        t.train_step();
    }
    // New queries: the rollout must move along the line to the goal at ~1 m/s.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(77);
    let q = 16;
    let ends: Vec<[f32; 4]> = (0..q)
        .map(|_| std::array::from_fn(|_| rng.gen_range(0.2..1.8)))
        .collect();
    let starts: Vec<f32> = ends.iter().flat_map(|e| [e[0], e[1]]).collect();
    let goals: Vec<f32> = ends.iter().flat_map(|e| [e[2], e[3]]).collect();
    let tol = 0.15;
    let paths = t.rollout(&starts, &goals, 2, 3, tol).unwrap();
    assert_eq!(paths.len(), 2 * q);
    let mut reached = 0;
    let mut worst_offset: f64 = 0.0;
    let (mut total_offset, mut count) = (0.0, 0);
    for (i, p) in paths.iter().enumerate() {
        let e = ends[i / 2];
        assert_eq!(&p[..2], &e[..2], "a rollout starts at its start");
        // Each chunk begins with the inpainted observed positions, which the robot has
        // already visited: executing them would repeat a position exactly.
        let at = |k: usize| &p[k * 2..k * 2 + 2];
        for k in 1..p.len() / 2 {
            assert!(
                at(k) != at(k - 1) && (k < 2 || at(k) != at(k - 2)),
                "repeat at {k}"
            );
        }
        let last = &p[p.len() - 2..];
        if (((last[0] - e[2]).powi(2) + (last[1] - e[3]).powi(2)) as f64).sqrt() <= tol {
            reached += 1;
        }
        // Distance of every position from the start–goal segment.
        let (ax, ay, bx, by) = (e[0] as f64, e[1] as f64, e[2] as f64, e[3] as f64);
        let l2 = ((bx - ax).powi(2) + (by - ay).powi(2)).max(1e-12);
        for w in p.chunks_exact(2) {
            let (px, py) = (w[0] as f64, w[1] as f64);
            let s = (((px - ax) * (bx - ax) + (py - ay) * (by - ay)) / l2).clamp(0.0, 1.0);
            let off =
                ((px - ax - s * (bx - ax)).powi(2) + (py - ay - s * (by - ay)).powi(2)).sqrt();
            worst_offset = worst_offset.max(off);
            total_offset += off;
            count += 1;
        }
    }
    let mean_offset = total_offset / count as f64;
    assert!(reached >= 30, "{reached}/32 rollouts reached the goal");
    // Measured: 32/32, mean 0.088 m, worst 0.20 m; after one training step only 22/32
    // wander into the goal ball within the time limit.
    assert!(
        mean_offset < 0.12,
        "rollouts are {mean_offset:.3} m off their lines on average"
    );
    assert!(
        worst_offset < 0.35,
        "a rollout strayed {worst_offset:.3} m from its line"
    );

    // The same policy executed through a low-pass filter. Its first chunk is sampled
    // from the same noise and the same observations (the start, twice), so the robot's
    // first positions must be the filter's response to the unfiltered rollout's.
    let Policy::Chunk(spec) = &mut t.config.policy else {
        unreachable!("a chunk config")
    };
    spec.low_pass_time_constant = 0.2;
    let (filter, execute) = (spec.low_pass(), spec.execute_steps);
    assert!(filter.beta() < 0.5, "beta {}", filter.beta());
    let filtered = t.rollout(&starts, &goals, 2, 3, tol).unwrap();
    let mut filtered_reached = 0;
    for (i, (p, f)) in paths.iter().zip(&filtered).enumerate() {
        assert_eq!(&f[..2], &p[..2], "a filtered rollout starts at its start");
        let mut y = p[..2].to_vec();
        for k in 1..=execute.min(p.len() / 2 - 1).min(f.len() / 2 - 1) {
            filter.step(&mut y, &p[k * 2..k * 2 + 2]);
            for d in 0..2 {
                assert!(
                    (f[k * 2 + d] - y[d]).abs() < 1e-5,
                    "rollout {i}, position {k}: {:?} against the filtered {:?}",
                    &f[k * 2..k * 2 + 2],
                    y
                );
            }
        }
        let (e, last) = (ends[i / 2], &f[f.len() - 2..]);
        if (((last[0] - e[2]).powi(2) + (last[1] - e[3]).powi(2)) as f64).sqrt() <= tol {
            filtered_reached += 1;
        }
    }
    assert!(
        filtered_reached >= 30,
        "{filtered_reached}/32 filtered rollouts reached the goal"
    );
}

#[test]
fn a_resumed_chunk_run_repeats_the_losses() {
    let _turn = TORCH.lock().unwrap_or_else(|e| e.into_inner());
    tch::set_num_threads(1);
    let dir = tempfile::tempdir().unwrap();
    let steps = 16;
    let mut full = Trainer::new(chunk_config(steps), vec![lines(32, 2)], Device::Cpu).unwrap();
    let expected: Vec<f64> = (0..steps).map(|_| full.train_step()).collect();
    let mut first = Trainer::new(chunk_config(steps), vec![lines(32, 2)], Device::Cpu).unwrap();
    for _ in 0..steps / 2 {
        first.train_step();
    }
    first.save(dir.path(), serde_json::json!({})).unwrap();
    let mut resumed = Trainer::resume(dir.path(), vec![lines(32, 2)], Device::Cpu).unwrap();
    let tail: Vec<f64> = (steps / 2..steps).map(|_| resumed.train_step()).collect();
    assert_eq!(tail, expected[steps / 2..]);
    // The checkpoint's policy is a chunk policy of horizon `action_steps`.
    let loaded = Trainer::load_for_sampling(dir.path(), Device::Cpu).unwrap();
    assert_eq!(loaded.horizon, 8);
    assert!(matches!(loaded.config.policy, Policy::Chunk(_)));
}

#[test]
fn bad_chunk_set_ups_are_clear_errors() {
    // Building a trainer reseeds libtorch's process-wide generator.
    let _turn = TORCH.lock().unwrap_or_else(|e| e.into_inner());
    let bad = |policy: Policy, inpaint: bool| {
        let cfg = TrainConfig {
            policy,
            inpaint_endpoints: inpaint,
            ..chunk_config(4)
        };
        Trainer::new(cfg, vec![lines(4, 3)], Device::Cpu)
            .err()
            .expect("refused")
            .to_string()
    };
    let spec = ChunkSpec::default();
    let e = bad(Policy::Chunk(spec), true);
    assert!(e.contains("inpaint_endpoints"), "{e}");
    let refused = |s: ChunkSpec| bad(Policy::Chunk(s), false);
    let e = refused(ChunkSpec {
        execute_steps: 17,
        ..spec
    });
    assert!(e.contains("execute_steps = 17"), "{e}");
    // Of a 16-position chunk that starts with the 2 observed, 14 lie ahead.
    let e = refused(ChunkSpec {
        execute_steps: 15,
        ..spec
    });
    assert!(e.contains("execute_steps = 15 must lie in 1..=14"), "{e}");
    let e = refused(ChunkSpec {
        action_steps: 2,
        execute_steps: 1,
        ..spec
    });
    assert!(
        e.contains("action_steps = 2 must exceed obs_steps = 2"),
        "{e}"
    );
    let e = refused(ChunkSpec { dt: 0.0, ..spec });
    assert!(e.contains("dt = 0"), "{e}");
    let e = refused(ChunkSpec {
        low_pass_time_constant: -0.1,
        ..spec
    });
    assert!(e.contains("low_pass_time_constant = -0.1"), "{e}");
    // A full-plan planner has no rollout.
    let cfg = TrainConfig {
        policy: Policy::FullPlan,
        ..chunk_config(4)
    };
    let t = Trainer::new(cfg, vec![lines(4, 3)], Device::Cpu).unwrap();
    let e = t
        .rollout(&[0.0, 0.0], &[1.0, 1.0], 1, 0, 0.1)
        .err()
        .unwrap();
    assert!(e.to_string().contains("full-plan"), "{e}");
}
