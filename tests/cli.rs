//! End-to-end tests of the `ambient` binary: paired generation through the OMPL and
//! Drake worker processes, determinism, resumption after SIGKILL, reading shards from
//! Python, and clear errors on bad input. Needs the venv (`cargo xtask test`).

use std::path::Path;

use ambient_datasets::manifest::Manifest;
use ambient_datasets::shard::{sha256_hex, ShardData};

mod common;
use common::{ambient, no_temporaries, python_json, run_err, run_ok, s, shard_files};

#[test]
fn paired_generation_is_deterministic_across_worker_counts_and_readable_from_python() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    let common = ["--dp", "6", "--dq", "60", "--shard-size", "25"];
    for (dir, workers) in [(&a, "1"), (&b, "2")] {
        let mut args = vec!["generate", "maze", "--out", s(dir), "--workers", workers];
        args.extend(common);
        run_ok(&args);
    }
    for sub in ["dp", "dq"] {
        let (sa, sb) = (shard_files(&a.join(sub)), shard_files(&b.join(sub)));
        assert!(!sa.is_empty());
        assert_eq!(sa, sb, "{sub} differs between 1 and 2 workers");
    }
    let dp = Manifest::load(&a.join("dp/manifest.json")).unwrap();
    let dq = Manifest::load(&a.join("dq/manifest.json")).unwrap();
    assert_eq!(
        (dp.generator.backend.as_str(), dp.counts.succeeded),
        ("drake", 6)
    );
    assert_eq!(
        (dq.generator.backend.as_str(), dq.counts.succeeded),
        ("ompl", 60)
    );
    assert_eq!(dq.shards.len(), 3);

    // Python's safetensors reads the same tensors, bit for bit.
    let script = common::NUMPY_TENSOR_DIGESTS;
    let mut files: Vec<String> = Vec::new();
    for sub in ["dp", "dq"] {
        for (f, _) in shard_files(&a.join(sub)) {
            files.push(s(&a.join(sub).join(f)).to_string());
        }
    }
    let mut args = vec!["-c".to_string(), script.to_string()];
    args.extend(files.iter().cloned());
    let py = python_json(&args);
    for f in &files {
        let (data, _) = ShardData::read(Path::new(f), 64, 2).unwrap();
        let n = data.len();
        let f32s =
            |v: &[f32]| sha256_hex(&v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<_>>());
        let expect = serde_json::json!({
            "start": ["float32", [n, 2], f32s(&data.start)],
            "goal": ["float32", [n, 2], f32s(&data.goal)],
            "plan": ["float32", [n, 64, 2], f32s(&data.plan)],
            "duration": ["float32", [n], f32s(&data.duration)],
            "query_index": ["int64", [n], sha256_hex(&data.query_index.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<_>>())],
        });
        assert_eq!(py[f], expect, "{f}");
    }

    // D_p and D_q answer the same queries slot by slot.
    let (pd, _) = ShardData::read(&a.join("dp/shard-00000.safetensors"), 64, 2).unwrap();
    let (qd, _) = ShardData::read(&a.join("dq/shard-00000.safetensors"), 64, 2).unwrap();
    assert_eq!(pd.start[..12], qd.start[..12]);
    assert_eq!(pd.goal[..12], qd.goal[..12]);

    let info = String::from_utf8(run_ok(&["dataset", "info", s(&a.join("dq"))]).stdout).unwrap();
    assert!(
        info.contains("60 of 60 requested") && info.contains("rrt (ompl)"),
        "{info}"
    );
    let svg = tmp.path().join("fig/maze.svg");
    run_ok(&[
        "dataset",
        "plot",
        s(&a.join("dp")),
        s(&a.join("dq")),
        "--out",
        s(&svg),
        "--n",
        "5",
    ]);
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.starts_with("<svg") && text.matches("<polyline").count() >= 10);
}

#[test]
fn a_killed_generation_resumes_to_identical_shards() {
    let tmp = tempfile::tempdir().unwrap();
    let (killed, reference) = (tmp.path().join("killed"), tmp.path().join("ref"));
    let args = |out: &Path| -> Vec<String> {
        [
            "generate",
            "maze",
            "--out",
            s(out),
            "--dp",
            "2",
            "--dq",
            "30000",
            "--shard-size",
            "50",
            // The native planner: resuming is the generator's, whichever planner fills the
            // shards, and OMPL's RRT would spend a minute on the three runs here.
            "--dq-planner",
            "native-rrt",
        ]
        .iter()
        .map(|x| x.to_string())
        .collect()
    };
    let a = args(&killed);
    let mut child = ambient(&a.iter().map(String::as_str).collect::<Vec<_>>())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let manifest = killed.join("dq/manifest.json");
    common::kill_after_shards(&mut child, &manifest, 3);

    // Whatever is listed is complete and checksummed; the dataset is marked incomplete.
    let m = Manifest::load(&manifest).unwrap();
    assert!(!m.complete && m.shards.len() < m.total_shards);
    for e in &m.shards {
        let bytes = std::fs::read(killed.join("dq").join(&e.file)).unwrap();
        assert_eq!(sha256_hex(&bytes), e.sha256);
    }
    run_err(
        &["dataset", "info", s(&killed.join("dq"))],
        &["incomplete", "resume"],
    );

    run_ok(&a.iter().map(String::as_str).collect::<Vec<_>>());
    run_ok(
        &args(&reference)
            .iter()
            .map(String::as_str)
            .collect::<Vec<_>>(),
    );
    assert_eq!(
        shard_files(&killed.join("dq")),
        shard_files(&reference.join("dq"))
    );
    let (mk, mr) = (
        Manifest::load(&manifest).unwrap(),
        Manifest::load(&reference.join("dq/manifest.json")).unwrap(),
    );
    assert!(mk.complete);
    assert_eq!(mk.shards, mr.shards);
    assert_eq!(mk.counts, mr.counts);
    let leftovers: Vec<_> = std::fs::read_dir(killed.join("dq"))
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with('.'))
        .collect();
    assert!(
        leftovers.len() <= 1,
        "at most the killed run's temporary file remains"
    );
}

#[test]
fn bad_input_gives_one_clear_error_line_and_no_output() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");

    let missing = tmp.path().join("missing.json");
    run_err(
        &[
            "generate",
            "maze",
            "--out",
            s(&out),
            "--scene",
            s(&missing),
            "--dp",
            "1",
            "--dq",
            "1",
        ],
        &["missing.json", "cannot read"],
    );
    let corrupt = tmp.path().join("corrupt.json");
    std::fs::write(
        &corrupt,
        "{\"format\": \"ambient-scene/maze2d\", \"version\": 1",
    )
    .unwrap();
    run_err(
        &["generate", "maze", "--out", s(&out), "--scene", s(&corrupt)],
        &["corrupt.json", "not a valid scene file"],
    );
    run_err(
        &["generate", "maze", "--out", s(&out), "--dq-planner", "prm"],
        &["--dq-planner", "prm"],
    );
    assert!(!out.exists(), "nothing written on bad input");

    // A dataset, then a request for the same folder on another scene.
    let scene_b = tmp.path().join("b.json");
    run_ok(&["scene", "maze", "--seed", "3", "--out", s(&scene_b)]);
    run_ok(&[
        "generate",
        "maze",
        "--out",
        s(&out),
        "--dp",
        "2",
        "--dq",
        "5",
        "--dq-planner",
        "native-rrt",
    ]);
    run_err(
        &[
            "generate",
            "maze",
            "--out",
            s(&out),
            "--scene",
            s(&scene_b),
            "--dp",
            "2",
            "--dq",
            "5",
            "--dq-planner",
            "native-rrt",
        ],
        &["different parameters", "scene.hash"],
    );
    let other = tmp.path().join("other");
    run_ok(&[
        "generate",
        "maze",
        "--out",
        s(&other),
        "--scene",
        s(&scene_b),
        "--dp",
        "2",
        "--dq",
        "5",
        "--dq-planner",
        "native-rrt",
    ]);
    run_err(
        &[
            "dataset",
            "plot",
            s(&out.join("dq")),
            s(&other.join("dq")),
            "--out",
            s(&tmp.path().join("x.svg")),
        ],
        &["manifest is for scene"],
    );

    let shard = out.join("dq/shard-00000.safetensors");
    std::fs::write(&shard, b"not a shard").unwrap();
    run_err(
        &["dataset", "info", s(&out.join("dq"))],
        &["shard-00000.safetensors"],
    );
    std::fs::remove_file(&shard).unwrap();
    run_err(
        &["dataset", "info", s(&out.join("dq"))],
        &["shard-00000.safetensors", "No such file"],
    );
    run_err(
        &["dataset", "info", s(&tmp.path().join("nowhere"))],
        &["nowhere", "manifest.json"],
    );
}

#[test]
fn train_then_plan_on_generated_data_and_bad_configs_fail_clearly() {
    let _torch = common::torch_lock();
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    run_ok(&[
        "generate",
        "maze",
        "--out",
        s(&data),
        "--dp",
        "4",
        "--dq",
        "40",
        "--dq-planner",
        "native-rrt",
    ]);
    let write = |name: &str, body: &str| {
        let p = tmp.path().join(name);
        std::fs::write(&p, body).unwrap();
        p
    };
    let cfg = write(
        "ambient.toml",
        &format!(
            "out = \"{}\"\ncheckpoint_every = 3\n[data]\ndp = [\"{}\"]\ndq = [{{ dir = \"{}\", sigma_tmin = 0.1 }}]\n\
             [train]\nrecipe = {{ kind = \"ambient\", weighting = \"uniform\" }}\nsteps = 6\nbatch_size = 8\n\
             [train.model]\ndown_dims = [16, 32]\nstep_embed_dim = 16\n",
            s(&tmp.path().join("run")),
            s(&data.join("dp")),
            s(&data.join("dq"))
        ),
    );
    let trained = run_ok(&["train", "--config", s(&cfg)]);
    // stderr is a pipe, so the bar is hidden and each checkpoint logs a progress line.
    let progress = |out: &std::process::Output| -> Vec<String> {
        String::from_utf8_lossy(&out.stderr)
            .lines()
            .filter_map(|l| l.split_once("train: ").map(|(_, r)| r.to_string()))
            .filter_map(|r| r.split_once(" (loss").map(|(step, _)| step.to_string()))
            .collect()
    };
    assert_eq!(progress(&trained), ["step 3/6", "step 6/6"]);
    let ckpt = tmp.path().join("run/checkpoint");
    let csv = std::fs::read_to_string(tmp.path().join("run/loss.csv")).unwrap();
    assert_eq!(csv.lines().count(), 7, "header and one row per step: {csv}");
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(ckpt.join("checkpoint.json")).unwrap())
            .unwrap();
    assert_eq!(meta["step"], 6);
    assert_eq!(meta["provenance"]["datasets"].as_array().unwrap().len(), 2);
    // --resume with more steps continues from the checkpoint.
    let resumed = run_ok(&["train", "--config", s(&cfg), "--resume", "--steps", "8"]);
    let csv = std::fs::read_to_string(tmp.path().join("run/loss.csv")).unwrap();
    assert_eq!(csv.lines().count(), 9);
    assert_eq!(progress(&resumed), ["step 8/8"]);

    let out = tmp.path().join("plans.safetensors");
    run_ok(&[
        "plan",
        "--checkpoint",
        s(&ckpt),
        "--start",
        "0.5,0.5",
        "--goal",
        "4.5,4.5",
        "--n",
        "3",
        "--out",
        s(&out),
    ]);
    let t = tch::Tensor::read_safetensors(&out).unwrap();
    assert_eq!(t[0].1.size(), vec![1, 3, 64, 2]);
    run_err(
        &[
            "plan",
            "--checkpoint",
            s(&ckpt),
            "--start",
            "0.5",
            "--goal",
            "4.5,4.5",
        ],
        &["--start", "has 1 values", "dof is 2"],
    );
    let nan_out = tmp.path().join("nan.safetensors");
    run_err(
        &[
            "plan",
            "--checkpoint",
            s(&ckpt),
            "--start",
            "0.5,nan",
            "--goal",
            "4.5,4.5",
            "--out",
            s(&nan_out),
        ],
        &["--start", "NaN", "finite"],
    );
    assert!(!nan_out.exists(), "no plans written for a NaN start");
    // One validation path for queries: outside the maze, inside a wall, wrong scene.
    let wall = ambient_scenes::Maze::default_maze().walls()[0];
    let in_wall = format!("{},{}", wall.center[0], wall.center[1]);
    for (goal, needles) in [
        ("99,4.5", &["--goal", "outside the maze's bounds"][..]),
        (
            in_wall.as_str(),
            &["--goal", "inside a wall or its 0.1 m padding"][..],
        ),
    ] {
        run_err(
            &[
                "plan",
                "--checkpoint",
                s(&ckpt),
                "--start",
                "0.5,0.5",
                "--goal",
                goal,
                "--out",
                s(&nan_out),
            ],
            needles,
        );
        assert!(!nan_out.exists());
    }
    run_err(
        &[
            "plan",
            "--checkpoint",
            s(&ckpt),
            "--start",
            "0.5,0.5",
            "--goal",
            "4.5,4.5",
            "--scene",
            s(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/assets/shelf-seed0.json")),
        ],
        &["dof 2", "dof 7"],
    );
    // A write that fails at the end (the destination is a folder) leaves nothing behind.
    let taken = tmp.path().join("taken.safetensors");
    std::fs::create_dir_all(taken.join("inside")).unwrap();
    run_err(
        &[
            "plan",
            "--checkpoint",
            s(&ckpt),
            "--start",
            "0.5,0.5",
            "--goal",
            "4.5,4.5",
            "--out",
            s(&taken),
        ],
        &["taken.safetensors", "cannot write"],
    );
    assert!(taken.join("inside").is_dir());
    no_temporaries(tmp.path());
    // Every reader fuzzed briefly (the long run is `ambient bench fuzz`, docs/BENCHMARKS.md):
    // no panics, every rejection one line naming its file.
    let fuzz = tmp.path().join("fuzz.json");
    run_ok(&[
        "bench",
        "fuzz",
        "--inputs",
        "150",
        "--jobs",
        "2",
        "--dataset",
        s(&data.join("dq")),
        "--checkpoint",
        s(&ckpt),
        "--out",
        s(&fuzz),
    ]);
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&fuzz).unwrap()).unwrap();
    let targets = report["targets"].as_array().unwrap();
    assert_eq!(targets.len(), 13, "{report}");
    for t in targets {
        assert_eq!(t["inputs"], 150, "{t}");
        assert_eq!(
            (t["panics"].as_u64(), t["rejected_unclearly"].as_u64()),
            (Some(0), Some(0)),
            "{t}"
        );
        // The mutations reach the readers' checks: most inputs are rejected.
        assert!(t["rejected_clearly"].as_u64().unwrap() > 30, "{t}");
    }
    run_err(
        &[
            "plan",
            "--checkpoint",
            s(&tmp.path().join("none")),
            "--start",
            "1,1",
            "--goal",
            "2,2",
        ],
        &["checkpoint.json"],
    );

    // annotate, then train on its per-sample sigmas.
    let ann = tmp.path().join("ann");
    run_ok(&[
        "annotate",
        "--dp",
        s(&data.join("dp")),
        "--dq",
        s(&data.join("dq")),
        "--steps",
        "20",
        "--out",
        s(&ann),
    ]);
    let sig = tch::Tensor::read_safetensors(ann.join("sigma.safetensors")).unwrap();
    assert!(sig.iter().all(|(_, t)| t.size() == vec![40]));
    let curve = std::fs::read_to_string(ann.join("curve.csv")).unwrap();
    assert_eq!(curve.lines().count(), 101, "header and one row per step");
    assert!(std::fs::read_to_string(ann.join("curve.svg"))
        .unwrap()
        .starts_with("<svg"));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(ann.join("annotation.json")).unwrap())
            .unwrap();
    assert!((0.0..=1.0).contains(&summary["sigma_tmin"].as_f64().unwrap()));
    let per_sample = write(
        "per_sample.toml",
        &format!(
            "out = \"{}\"\n[data]\ndp = [\"{}\"]\ndq = [{{ dir = \"{}\", annotations = \"{}\" }}]\n\
             [train]\nrecipe = {{ kind = \"ambient\", weighting = \"uniform\" }}\nsteps = 2\nbatch_size = 8\n\
             [train.model]\ndown_dims = [16, 32]\nstep_embed_dim = 16\n",
            s(&tmp.path().join("run2")),
            s(&data.join("dp")),
            s(&data.join("dq")),
            s(&ann.join("sigma.safetensors"))
        ),
    );
    run_ok(&["train", "--config", s(&per_sample)]);

    let base = format!("out = \"x\"\n[data]\ndp = [\"{}\"]\n", s(&data.join("dp")));
    let dq = format!("dq = [{{ dir = \"{}\" }}]\n", s(&data.join("dq")));
    let bad = write(
        "recipe.toml",
        &format!("{base}[train]\nrecipe = {{ kind = \"magic\" }}\n"),
    );
    let out = ambient(&["train", "--config", s(&bad)]).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success()
            && err.contains("recipe.toml")
            && err.contains("unknown variant `magic`"),
        "{err}"
    );
    let bad = write(
        "alpha.toml",
        &format!("{base}{dq}[train]\nrecipe = {{ kind = \"cotrain\", alpha = 1.5 }}\n"),
    );
    run_err(&["train", "--config", s(&bad)], &["alpha = 1.5"]);
    let sig = format!(
        "dq = [{{ dir = \"{}\", sigma_tmin = -0.2 }}]\n",
        s(&data.join("dq"))
    );
    let bad = write(
        "sigma.toml",
        &format!(
            "{base}{sig}[train]\nrecipe = {{ kind = \"ambient\", weighting = \"uniform\" }}\n"
        ),
    );
    run_err(&["train", "--config", s(&bad)], &["sigma_tmin = -0.2"]);
    let other_scene = tmp.path().join("other");
    let scene = tmp.path().join("s.json");
    run_ok(&["scene", "maze", "--seed", "4", "--out", s(&scene)]);
    run_ok(&[
        "generate",
        "maze",
        "--out",
        s(&other_scene),
        "--scene",
        s(&scene),
        "--dp",
        "2",
        "--dq",
        "4",
        "--dq-planner",
        "native-rrt",
    ]);
    let mixed = format!(
        "dq = [{{ dir = \"{}\", sigma_tmin = 0.1 }}]\n",
        s(&other_scene.join("dq"))
    );
    let bad = write(
        "scene.toml",
        &format!(
            "{base}{mixed}[train]\nrecipe = {{ kind = \"ambient\", weighting = \"uniform\" }}\n"
        ),
    );
    run_err(&["train", "--config", s(&bad)], &["manifest is for scene"]);
}

#[test]
fn a_killed_training_run_resumes_to_the_same_losses() {
    let _torch = common::torch_lock();
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    run_ok(&[
        "generate",
        "maze",
        "--out",
        s(&data),
        "--dp",
        "4",
        "--dq",
        "40",
        "--dq-planner",
        "native-rrt",
    ]);
    let cfg = |out: &Path| {
        let p = tmp.path().join(format!(
            "{}.toml",
            out.file_name().unwrap().to_string_lossy()
        ));
        std::fs::write(
            &p,
            format!(
                "out = \"{}\"\ncheckpoint_every = 25\nsnapshot_every = 70\n[data]\ndp = [\"{}\"]\ndq = [{{ dir = \"{}\", sigma_tmin = 0.1 }}]\n\
                 [train]\nrecipe = {{ kind = \"ambient\", weighting = \"uniform\" }}\nsteps = 300\nbatch_size = 16\n\
                 [train.model]\ndown_dims = [16, 32]\nstep_embed_dim = 16\n",
                s(out),
                s(&data.join("dp")),
                s(&data.join("dq"))
            ),
        )
        .unwrap();
        p
    };
    let (killed, reference) = (tmp.path().join("killed"), tmp.path().join("reference"));
    let killed_cfg = cfg(&killed);
    let mut child = ambient(&["train", "--config", s(&killed_cfg)])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    common::kill_at_checkpoint_step(&mut child, &killed.join("checkpoint/checkpoint.json"), 50);
    run_ok(&["train", "--config", s(&killed_cfg), "--resume"]);
    run_ok(&["train", "--config", s(&cfg(&reference))]);
    let (a, b) = (
        std::fs::read_to_string(killed.join("loss.csv")).unwrap(),
        std::fs::read_to_string(reference.join("loss.csv")).unwrap(),
    );
    assert_eq!(a.lines().count(), 301);
    assert_eq!(
        a, b,
        "the resumed run's loss curve equals the uninterrupted one"
    );
    // Snapshots every 70 steps and at the last, each the run's state at its step,
    // whether or not the run was killed in between.
    let listed = |run: &Path| -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(run.join("snapshots"))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    };
    let names: Vec<String> = [70, 140, 210, 280, 300]
        .iter()
        .map(|k| format!("step-{k:06}"))
        .collect();
    assert_eq!(listed(&killed), names);
    assert_eq!(listed(&reference), names);
    for name in &names {
        let (k, r) = (
            killed.join("snapshots").join(name),
            reference.join("snapshots").join(name),
        );
        let meta: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(k.join("checkpoint.json")).unwrap())
                .unwrap();
        assert_eq!(format!("step-{:06}", meta["step"].as_u64().unwrap()), *name);
        assert_eq!(
            std::fs::read(k.join("ema.safetensors")).unwrap(),
            std::fs::read(r.join("ema.safetensors")).unwrap(),
            "{name}: the resumed run's snapshot differs from the uninterrupted one's"
        );
    }
    assert_eq!(
        std::fs::read(reference.join("snapshots/step-000300/ema.safetensors")).unwrap(),
        std::fs::read(reference.join("checkpoint/ema.safetensors")).unwrap(),
    );
    assert!(!reference
        .join("snapshots/step-000070/optimizer.safetensors")
        .exists());
}

/// `ambient info` names the torch it links and loads libtorch's CUDA support (the pinned
/// wheel ships it); without a GPU, `--device cuda` is one clear error, not a crash.
#[test]
fn info_reports_torch_and_cuda_and_cuda_without_a_gpu_is_a_clear_error() {
    let out = run_ok(&["info"]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    let line = |key: &str| {
        stdout
            .lines()
            .find_map(|l| l.strip_prefix(key))
            .unwrap_or_else(|| panic!("no `{key}` line: {stdout}"))
            .to_string()
    };
    let torch = line("torch: ");
    assert!(torch.starts_with("2."), "{torch}");
    let libtorch = line("libtorch: ");
    assert!(libtorch.ends_with("/libtorch_cpu.so"), "{libtorch}");
    let ships_cuda = std::path::Path::new(&libtorch)
        .with_file_name("libtorch_cuda.so")
        .exists();
    let support = line("CUDA support: ");
    assert_eq!(
        support.starts_with("loaded (") && support.contains("libtorch_cuda.so"),
        ships_cuda,
        "{support}"
    );
    let devices: usize = line("CUDA devices: ").parse().unwrap();
    if devices == 0 {
        let tmp = tempfile::tempdir().unwrap();
        let cfg =
            std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("configs/maze_ambient.toml");
        let data = tmp.path().join("none");
        run_err(
            &[
                "train",
                "--config",
                s(&cfg),
                "--dp",
                s(&data),
                "--dq",
                s(&data),
                "--out",
                s(&tmp.path().join("out")),
                "--device",
                "cuda",
            ],
            &["device = \"cuda\"", "no CUDA device"],
        );
    }
}
