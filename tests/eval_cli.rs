//! End-to-end tests of `ambient eval`, `sweep`, `psd` and `demo` on tiny settings.

use std::ffi::OsStr;
use std::path::{Path, PathBuf};

mod common;
use common::{check_fixture, python_json, run_err, run_ok, s, sweep_figures};

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn tiny_sweep(out: &Path, steps: usize, together: bool) -> String {
    format!(
        "out = \"{}\"\ncheckpoint_every = 5\ntrain_together = {together}\n\
         [data]\ndp = 6\ndq = 30\ndq_planner = \"native-rrt\"\n\
         [eval]\nqueries = 12\nbest_of = 3\n\
         [grid]\ncotrain_alpha = [0.1]\nambient_sigma_tmin = [0.1]\nablation_sigma_tmin = []\n\
         [train]\ninpaint_endpoints = true\nsteps = {steps}\nbatch_size = 8\n\
         [train.model]\ndown_dims = [16, 32]\nstep_embed_dim = 16\n",
        s(out)
    )
}

#[test]
fn sweep_writes_the_reports_never_retrains_and_its_files_recheck_in_scipy() {
    let _torch = common::torch_lock();
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("sweep");
    let cfg = tmp.path().join("sweep.toml");
    std::fs::write(&cfg, tiny_sweep(&out, 12, false)).unwrap();
    run_ok(&["sweep", "--config", s(&cfg)]);
    // The figures of this configuration were recorded before the experiment layer moved
    // into the library (issue 16): the move must not change one of them.
    check_fixture("maze_sweep_open_loop", &sweep_figures(&out, None));
    // The same sweep with its three runs trained together as one network (the default)
    // gives the same figures to floating-point tolerance.
    let out2 = tmp.path().join("together");
    let cfg2 = tmp.path().join("together.toml");
    std::fs::write(&cfg2, tiny_sweep(&out2, 12, true)).unwrap();
    run_ok(&["sweep", "--config", s(&cfg2)]);
    common::assert_figures_close(
        &sweep_figures(&out, None),
        &sweep_figures(&out2, None),
        1e-4,
        "figures",
    );
    let timing = json(&out2.join("runs/filter/train-time.json"));
    assert_eq!(timing["trained_together"], 3, "{timing}");
    // Each run's share of the steps taken together; the three add up to no more than
    // the session.
    let shares: f64 = ["filter", "cotrain-alpha-0.1", "ambient-sigma-0.1"]
        .iter()
        .map(|r| {
            let t = json(&out2.join("runs").join(r).join("train-time.json"));
            let share = t["wall_time_s"].as_f64().unwrap();
            assert!(share > 0.0, "{r}: {t}");
            share
        })
        .sum();
    assert!(
        shares <= timing["session_wall_time_s"].as_f64().unwrap(),
        "{shares}: {timing}"
    );
    let md2 = std::fs::read_to_string(out2.join("results.md")).unwrap();
    assert!(md2.contains("(its share; 3 trained together)"), "{md2}");
    let res = json(&out.join("results.json"));
    let runs = res["runs"].as_array().unwrap();
    let names: Vec<&str> = runs.iter().map(|r| r["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["filter", "cotrain-alpha-0.1", "ambient-sigma-0.1"]);
    assert_eq!(res["datasets"].as_array().unwrap().len(), 2);
    let md = std::fs::read_to_string(out.join("results.md")).unwrap();
    for needle in [
        "Data filtering",
        "Co-training",
        "Ambient",
        "α = 0.1",
        "PSD slope",
    ] {
        assert!(md.contains(needle), "{needle} missing from results.md");
    }
    assert!(std::fs::read(out.join("pareto.png"))
        .unwrap()
        .starts_with(b"\x89PNG"));
    assert!(std::fs::read_to_string(out.join("pareto.svg"))
        .unwrap()
        .contains("<svg"));

    // A second call reads every finished run back: no checkpoint is rewritten.
    let stamp = |name: &str| {
        std::fs::metadata(
            out.join("runs")
                .join(name)
                .join("checkpoint/checkpoint.json"),
        )
        .unwrap()
        .modified()
        .unwrap()
    };
    let before: Vec<_> = names.iter().map(|n| stamp(n)).collect();
    run_ok(&["sweep", "--config", s(&cfg)]);
    let after: Vec<_> = names.iter().map(|n| stamp(n)).collect();
    assert_eq!(before, after, "a finished run was retrained");
    // Each report blocked by a folder: one error naming it, the folder untouched, no
    // temporary left; the finished runs are read back, not redone.
    for name in ["results.json", "pareto.svg", "pareto.png", "results.md"] {
        let path = out.join(name);
        std::fs::remove_file(&path).unwrap();
        std::fs::create_dir_all(path.join("inside")).unwrap();
        run_err(&["sweep", "--config", s(&cfg)], &[name]);
        assert!(path.join("inside").is_dir(), "{name}: folder touched");
        common::no_temporaries(&out);
        std::fs::remove_dir_all(&path).unwrap();
    }
    run_ok(&["sweep", "--config", s(&cfg)]);
    assert_eq!(before, names.iter().map(|n| stamp(n)).collect::<Vec<_>>());
    // The datasets' rows are kept (dataset-rows/) and read back, not rechecked: a kept
    // figure changed by hand is what a rerun reports, until the key it was computed
    // from (here the shards' checksums) no longer matches the data.
    let kept = out.join("dataset-rows/dq.json");
    let dq_rate = |out: &Path| {
        json(&out.join("results.json"))["datasets"][1]["metrics"]["success_rate"].clone()
    };
    let true_rate = dq_rate(&out);
    let mut row = json(&kept);
    assert_eq!(row["row"]["metrics"]["success_rate"], true_rate);
    row["row"]["metrics"]["success_rate"] = serde_json::json!(0.123);
    std::fs::write(&kept, row.to_string()).unwrap();
    run_ok(&["sweep", "--config", s(&cfg)]);
    assert_eq!(dq_rate(&out), 0.123, "the kept row was not read back");
    row["key"]["shards"][0] = serde_json::json!("sha256:0");
    std::fs::write(&kept, row.to_string()).unwrap();
    run_ok(&["sweep", "--config", s(&cfg)]);
    assert_eq!(dq_rate(&out), true_rate, "a row of other data was reused");
    // A changed config for the same folders is refused, not mixed in.
    std::fs::write(&cfg, tiny_sweep(&out, 13, false)).unwrap();
    run_err(&["sweep", "--config", s(&cfg)], &["another config"]);

    // The eval files recheck with SciPy: selected plans, success count, smoothness.
    let eval_dir = out.join("runs/cotrain-alpha-0.1/eval");
    let report = json(&eval_dir.join("eval.json"));
    let script =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("python/ambient_ref/recheck_eval.py");
    let re = python_json(&[script.as_os_str(), eval_dir.as_os_str()]);
    assert_eq!(re["queries"], 12);
    assert_eq!(re["candidates"], 3);
    // Collisions decided by the script itself (exact segment–box depths against the
    // scene file's walls): every candidate's count of colliding checks is ours.
    assert_eq!(re["independent_colliding_checks_agree"], true, "{re}");
    assert_eq!(re["independent_success_agree"], true, "{re}");
    assert_eq!(re["independent_compared"], 36, "{re}");
    assert_eq!(re["independent_successes"], report["metrics"]["successes"]);
    assert_eq!(re["selected_in_range"], true);
    assert_eq!(re["successes"], report["metrics"]["successes"]);
    assert!(re["max_rel_diff_stored_smoothness"].as_f64().unwrap() < 1e-6);
    // Endpoint inpainting: every selected plan starts and ends on its query.
    assert!(re["max_start_error"].as_f64().unwrap() < 1e-5);
    assert!(re["max_goal_error"].as_f64().unwrap() < 1e-5);
    if let Some(m) = report["metrics"]["smoothness"]["mean"].as_f64() {
        let r = re["smoothness_successful"].as_f64().unwrap();
        assert!((m - r).abs() / r < 1e-6, "{m} vs SciPy {r}");
    }
}

#[test]
fn a_closed_loop_sweep_rolls_out_chunk_policies_and_its_files_recheck_in_scipy() {
    let _torch = common::torch_lock();
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("sweep");
    let cfg = tmp.path().join("sweep.toml");
    std::fs::write(
        &cfg,
        format!(
            "out = \"{}\"\ncheckpoint_every = 5\nsnapshot_every = 3\n\
             [data]\ndp = 4\ndq = 20\nhorizon = 96\ndq_planner = \"native-rrt\"\n\
             [eval]\nqueries = 6\nbest_of = 2\nselect_snapshot = {{ queries = 4, seed = 5 }}\n\
             [grid]\nfilter = false\ncotrain_alpha = []\nambient_sigma_tmin = [0.1]\n\
             ablation_sigma_tmin = []\n\
             [train]\nsteps = 6\nbatch_size = 8\n\
             policy = {{ kind = \"chunk\", action_steps = 8, execute_steps = 4, time_limit = 2.0 }}\n\
             [train.model]\ndown_dims = [16, 32]\nstep_embed_dim = 16\n",
            s(&out)
        ),
    )
    .unwrap();
    run_ok(&["sweep", "--config", s(&cfg)]);
    check_fixture("maze_sweep_closed_loop", &sweep_figures(&out, None));
    let md = std::fs::read_to_string(out.join("results.md")).unwrap();
    assert!(md.contains("closed-loop rollouts"), "{md}");
    let eval_dir = out.join("runs/ambient-sigma-0.1/eval");
    let report = json(&eval_dir.join("eval.json"));
    assert_eq!(report["rollout"]["dt"], 0.1);
    // Snapshots at steps 3 and 6, each scored on 4 validation queries (seed 5); the run
    // is reported, on the 6 test queries, at the one with the best validation success.
    let run = &json(&out.join("results.json"))["runs"][0];
    let scores = run["snapshots"].as_array().unwrap();
    let steps: Vec<u64> = scores.iter().map(|v| v["step"].as_u64().unwrap()).collect();
    assert_eq!(steps, [3, 6]);
    let rate = |v: &serde_json::Value| v["metrics"]["success_rate"].as_f64().unwrap();
    let top = scores.iter().map(rate).fold(0.0, f64::max);
    let chosen = run["snapshot_step"].as_u64().unwrap();
    let chosen_score = scores.iter().find(|v| v["step"] == chosen).unwrap();
    assert!(rate(chosen_score) >= top - 0.01, "{run}");
    assert_eq!(report["checkpoint_step"], chosen);
    assert!(
        report["path"]
            .as_str()
            .unwrap()
            .ends_with(&format!("snapshots/step-{chosen:06}")),
        "{report}"
    );
    assert_eq!(report["config"]["queries"], 6);
    let validation = json(&out.join("runs/ambient-sigma-0.1/validation/step-000003/eval.json"));
    assert_eq!(
        (
            &validation["config"]["queries"],
            &validation["config"]["seed"]
        ),
        (&serde_json::json!(4), &serde_json::json!(5))
    );
    let csv = std::fs::read_to_string(out.join("runs/ambient-sigma-0.1/snapshots.csv")).unwrap();
    assert_eq!(csv.lines().count(), 3, "{csv}");
    assert!(md.contains("Snapshots on the validation queries"), "{md}");
    // Rollouts are trajectories at 10 Hz: each starts on its query and lasts at most the
    // time limit (2 s: 21 positions), or ends within the goal tolerance sooner.
    let script_recheck =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("python/ambient_ref/recheck_eval.py");
    let re = python_json(&[script_recheck.as_os_str(), eval_dir.as_os_str()]);
    assert_eq!(re["queries"], 6);
    assert_eq!(re["candidates"], 2);
    assert_eq!(re["independent_colliding_checks_agree"], true, "{re}");
    assert_eq!(re["independent_success_agree"], true, "{re}");
    assert_eq!(re["successes"], report["metrics"]["successes"]);
    assert!(re["max_start_error"].as_f64().unwrap() < 1e-6);
    assert!(re["max_length"].as_i64().unwrap() <= 21, "{re}");
    assert!(re["max_rel_diff_stored_smoothness"].as_f64().unwrap() < 1e-6);
    assert!(md.contains("starting with the 2 observed"), "{md}");
    // Roughness by position within the executed chunks: one figure per executed step.
    let script =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("python/ambient_ref/chunk_boundaries.py");
    let data = out.join("data/dq");
    let cb = python_json(&[script.as_os_str(), eval_dir.as_os_str(), data.as_os_str()]);
    // A dataset folder: its plans at 10 Hz, one figure (RRT paths turn: not zero).
    let dq = cb[data.to_str().unwrap()]["mean_sq_accel"]
        .as_f64()
        .unwrap();
    assert!(dq > 0.0 && dq.is_finite(), "{cb}");
    let phases = cb[eval_dir.to_str().unwrap()]["mean_sq_accel_by_phase"]
        .as_array()
        .unwrap()
        .clone();
    assert_eq!(phases.len(), 4, "{cb}");
    assert!(
        phases.iter().all(|v| v.as_f64().is_some_and(|x| x >= 0.0)),
        "{cb}"
    );

    // A second evaluation of the same runs, labelled, through a low-pass filter and with
    // DDPM: a sweep file that differs only in [eval] retrains nothing and overwrites
    // nothing of the first.
    let labelled = tmp.path().join("sweep-lp.toml");
    let text = std::fs::read_to_string(&cfg).unwrap().replace(
        "[eval]\n",
        "[eval]\nlabel = \"lp\"\nlow_pass_time_constant = 0.2\n\
         diffusion_sampler = { kind = \"ddpm\" }\n",
    );
    std::fs::write(&labelled, text).unwrap();
    let run_dir = out.join("runs/ambient-sigma-0.1");
    let trained = std::fs::read(run_dir.join("train-time.json")).unwrap();
    let first_report = std::fs::read(eval_dir.join("eval.json")).unwrap();
    // The datasets' rows do not depend on the label: the labelled sweep reads back the
    // unlabelled one's and rechecks no plan.
    let rows = out.join("dataset-rows/dq.json");
    let kept_rows = std::fs::metadata(&rows).unwrap().modified().unwrap();
    run_ok(&["sweep", "--config", s(&labelled)]);
    assert_eq!(
        std::fs::metadata(&rows).unwrap().modified().unwrap(),
        kept_rows
    );
    assert!(
        !out.join("dataset-rows-lp").exists(),
        "the labelled sweep kept rows of its own"
    );
    assert_eq!(
        json(&out.join("results-lp.json"))["datasets"],
        json(&out.join("results.json"))["datasets"]
    );
    check_fixture(
        "maze_sweep_closed_loop_lp",
        &sweep_figures(&out, Some("lp")),
    );
    assert_eq!(
        std::fs::read(run_dir.join("train-time.json")).unwrap(),
        trained
    );
    assert_eq!(
        std::fs::read(eval_dir.join("eval.json")).unwrap(),
        first_report
    );
    assert_eq!(std::fs::read_to_string(out.join("results.md")).unwrap(), md);
    let lp_md = std::fs::read_to_string(out.join("results-lp.md")).unwrap();
    assert!(
        lp_md.contains("low-pass filter of time constant 0.2 s") && lp_md.contains("DDPM-100"),
        "{lp_md}"
    );
    assert!(lp_md.contains("runs/NAME/snapshots-lp.csv"), "{lp_md}");
    assert!(out.join("pareto-lp.png").exists() && out.join("results-lp.json").exists());
    let lp = json(&run_dir.join("eval-lp/eval.json"));
    assert_eq!(lp["rollout"]["low_pass_time_constant"], 0.2);
    assert_eq!(lp["config"]["diffusion_sampler"]["kind"], "ddpm");
    let lp_validation = json(&run_dir.join("validation-lp/step-000006/eval.json"));
    assert_eq!(lp_validation["rollout"]["low_pass_time_constant"], 0.2);
    let lp_csv = std::fs::read_to_string(run_dir.join("snapshots-lp.csv")).unwrap();
    assert_eq!(lp_csv.lines().count(), 3, "{lp_csv}");
    let re = python_json(&[
        script_recheck.as_os_str(),
        run_dir.join("eval-lp").as_os_str(),
    ]);
    assert_eq!(re["successes"], lp["metrics"]["successes"]);
    assert!(re["max_start_error"].as_f64().unwrap() < 1e-6, "{re}");
    assert!(re["max_rel_diff_stored_smoothness"].as_f64().unwrap() < 1e-6);

    // `ambient plan` on the chunk policy writes its rollouts with their lengths.
    let plans = tmp.path().join("plans.safetensors");
    let ckpt = out.join("runs/ambient-sigma-0.1/checkpoint");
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
        s(&plans),
    ]);
    let code = "import sys, json; from safetensors.numpy import load_file; \
                d = load_file(sys.argv[1]); \
                print(json.dumps({'plans': list(d['plans'].shape), 'lengths': d['lengths'].tolist(), \
                'start': d['plans'][0, :, 0].tolist()}))";
    let got = python_json(&[OsStr::new("-c"), OsStr::new(code), plans.as_os_str()]);
    assert_eq!(got["plans"][0], 1);
    assert_eq!(got["plans"][1], 3);
    for (k, l) in got["lengths"][0].as_array().unwrap().iter().enumerate() {
        assert!((2..=301).contains(&l.as_i64().unwrap()), "rollout {k}: {l}");
        assert_eq!(got["start"][k], serde_json::json!([0.5, 0.5]));
    }
}

#[test]
fn eval_checks_its_checkpoint_and_scores_datasets() {
    let _torch = common::torch_lock();
    let tmp = tempfile::tempdir().unwrap();
    run_err(
        &["eval", "--checkpoint", s(&tmp.path().join("missing"))],
        &["missing", "no checkpoint"],
    );
    // Datasets on another maze (generator seed 3).
    let scene = tmp.path().join("maze3.json");
    run_ok(&["scene", "maze", "--seed", "3", "--out", s(&scene)]);
    let data = tmp.path().join("data");
    run_ok(&[
        "generate",
        "maze",
        "--out",
        s(&data),
        "--scene",
        s(&scene),
        "--dp",
        "3",
        "--dq",
        "10",
        "--dq-planner",
        "native-rrt",
    ]);
    let out = run_ok(&["eval", "--dataset", s(&data.join("dq"))]);
    let line = String::from_utf8_lossy(&out.stdout);
    assert!(
        line.contains("success 100.0 %"),
        "RRT plans are collision-free: {line}"
    );
    let cfg = tmp.path().join("train.toml");
    std::fs::write(
        &cfg,
        format!(
            "out = \"{}\"\n[data]\ndp = [\"{}\"]\n[train]\nsteps = 2\nbatch_size = 4\n\
             [train.model]\ndown_dims = [16, 32]\nstep_embed_dim = 16\n",
            s(&tmp.path().join("run")),
            s(&data.join("dp"))
        ),
    )
    .unwrap();
    run_ok(&["train", "--config", s(&cfg)]);
    let ckpt = tmp.path().join("run/checkpoint");
    // Evaluated on the default maze: refused, naming both scenes.
    run_err(
        &["eval", "--checkpoint", s(&ckpt), "--queries", "2"],
        &["trained on scene", "sha256:"],
    );
    // On its own scene it runs.
    let eval_out = tmp.path().join("eval");
    run_ok(&[
        "eval",
        "--checkpoint",
        s(&ckpt),
        "--scene",
        s(&scene),
        "--queries",
        "3",
        "--out",
        s(&eval_out),
    ]);
    let r = json(&eval_out.join("eval.json"));
    assert_eq!(r["metrics"]["count"], 3);
    assert!(eval_out.join("plans.svg").exists());
    // A full-plan planner executes no actions to filter, and nothing is written.
    let lp_out = tmp.path().join("eval-lp");
    let mut args = vec!["eval", "--checkpoint", s(&ckpt), "--scene", s(&scene)];
    args.extend(["--low-pass-tau", "0.1", "--out", s(&lp_out)]);
    run_err(&args, &["--low-pass-tau 0.1", "full plans"]);
    assert!(!lp_out.exists());
    // Another reverse process than the checkpoint's: recorded, and other plans.
    let ddpm_out = tmp.path().join("eval-ddpm");
    let mut args = vec!["eval", "--checkpoint", s(&ckpt), "--scene", s(&scene)];
    args.extend(["--queries", "3", "--out", s(&ddpm_out)]);
    run_ok(&[args.as_slice(), &["--diffusion-sampler", "ddpm"]].concat());
    let d = json(&ddpm_out.join("eval.json"));
    assert_eq!(d["config"]["diffusion_sampler"]["kind"], "ddpm");
    assert!(r["config"]["diffusion_sampler"].is_null());
    assert_ne!(
        std::fs::read(ddpm_out.join("plans.safetensors")).unwrap(),
        std::fs::read(eval_out.join("plans.safetensors")).unwrap()
    );
    run_err(
        &[args.as_slice(), &["--diffusion-sampler", "ddim:0"]].concat(),
        &["ddim:0", "whole number"],
    );
    // Plans projected onto a cubic B-spline of 8 control points: SciPy's constrained
    // least squares of the same raw plans (the run above without the flag), the ends
    // kept exactly, every plan smoother; recorded in the report.
    let spline_out = tmp.path().join("eval-spline");
    let mut args = vec!["eval", "--checkpoint", s(&ckpt), "--scene", s(&scene)];
    args.extend(["--queries", "3"]);
    run_ok(
        &[
            args.as_slice(),
            &["--spline-control-points", "8", "--out", s(&spline_out)],
        ]
        .concat(),
    );
    assert_eq!(
        json(&spline_out.join("eval.json"))["config"]["spline_control_points"],
        8
    );
    let script =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("python/ambient_ref/spline_projection.py");
    let sp = python_json(&[
        script.as_os_str(),
        eval_out.as_os_str(),
        spline_out.as_os_str(),
        OsStr::new("8"),
    ]);
    assert_eq!(sp["plans"], 3);
    assert!(sp["max_difference"].as_f64().unwrap() < 1e-4, "{sp}");
    assert!(sp["max_end_displacement"].as_f64().unwrap() < 1e-5, "{sp}");
    assert!(
        sp["smoothness_projected"].as_f64().unwrap() < sp["smoothness_raw"].as_f64().unwrap(),
        "{sp}"
    );
    run_err(
        &[args.as_slice(), &["--spline-control-points", "3"]].concat(),
        &["control_points = 3", "at least 4"],
    );
    run_err(
        &[args.as_slice(), &["--spline-control-points", "65"]].concat(),
        &["control_points = 65", "64 waypoints"],
    );
    // A checkpoint for another dof is refused.
    let meta_path = ckpt.join("checkpoint.json");
    let mut meta = json(&meta_path);
    meta["dof"] = 7.into();
    std::fs::write(&meta_path, meta.to_string()).unwrap();
    run_err(
        &["eval", "--checkpoint", s(&ckpt), "--scene", s(&scene)],
        &["dof 7"],
    );
}

#[test]
fn psd_and_demo_run_end_to_end_on_tiny_settings() {
    let _torch = common::torch_lock();
    let tmp = tempfile::tempdir().unwrap();
    let demo = tmp.path().join("demo");
    let out = run_ok(&[
        "demo",
        "--out",
        s(&demo),
        "--dp",
        "5",
        "--dq",
        "20",
        "--steps",
        "4",
        "--queries",
        "4",
        "--best-of",
        "2",
        "--arm-planner",
        s(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("models/shelf-ambient")),
        "--arm-queries",
        "2",
        "--arm-best-of",
        "2",
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("results.md"), "{stdout}");
    // The arm part: the shipped planner's plans, checked, one viewer page per query.
    let arm = json(&demo.join("arm/eval/eval.json"));
    assert_eq!(arm["metrics"]["count"], 2, "{arm}");
    assert_eq!(arm["scene"]["kind"], "arm");
    for k in 0..2 {
        let page = std::fs::read_to_string(demo.join(format!("arm/query-{k}.html"))).unwrap();
        assert!(page.contains("meshcat"), "query-{k}.html is a viewer page");
    }
    assert!(stdout.contains("held-out shelf queries"), "{stdout}");
    // Best of 1 and best of N side by side, the second from the same trained runs.
    assert!(
        stdout.contains("best of 1") && stdout.contains("best of 2"),
        "{stdout}"
    );
    let best = json(&demo.join("results-best-of-2.json"));
    assert_eq!(best["config"]["eval"]["best_of"], 2);
    assert_eq!(best["runs"].as_array().unwrap().len(), 3);
    for f in [
        "results.md",
        "results.json",
        "pareto.svg",
        "pareto.png",
        "datasets.svg",
    ] {
        assert!(demo.join(f).exists(), "{f} missing");
    }
    assert_eq!(
        json(&demo.join("results.json"))["runs"]
            .as_array()
            .unwrap()
            .len(),
        3
    );
    let svg = tmp.path().join("psd.svg");
    let out = run_ok(&[
        "psd",
        s(&demo.join("data/dp")),
        s(&demo.join("data/dq")),
        "--out",
        s(&svg),
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(stdout.matches("PSD slope").count(), 2, "{stdout}");
    let figures = json(&svg.with_extension("json"));
    let slope = figures[s(&demo.join("data/dp"))]["slope"].as_f64().unwrap();
    assert!(
        slope < -1.0,
        "smooth GCS plans have a red spectrum: {slope}"
    );
}

/// A sweep's runs trained together, killed mid-way, resume to the loss curves and
/// snapshots of an uninterrupted sweep.
#[test]
fn a_killed_sweep_trained_together_resumes_to_the_same_losses_and_snapshots() {
    let _torch = common::torch_lock();
    let tmp = tempfile::tempdir().unwrap();
    let cfg = |out: &Path| {
        let p = out.with_extension("toml");
        std::fs::write(
            &p,
            format!(
                "out = \"{}\"\ncheckpoint_every = 25\nsnapshot_every = 70\n\
                 [data]\ndp = 6\ndq = 30\ndq_planner = \"native-rrt\"\n\
                 [eval]\nqueries = 4\nbest_of = 1\n\
                 [grid]\ncotrain_alpha = [0.1]\nambient_sigma_tmin = [0.1]\nablation_sigma_tmin = []\n\
                 [train]\nsteps = 300\nbatch_size = 16\n\
                 [train.model]\ndown_dims = [16, 32]\nstep_embed_dim = 16\n",
                s(out)
            ),
        )
        .unwrap();
        p
    };
    let (killed, reference) = (tmp.path().join("killed"), tmp.path().join("reference"));
    let killed_cfg = cfg(&killed);
    let mut child = common::ambient(&["sweep", "--config", s(&killed_cfg)])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    common::kill_at_checkpoint_step(
        &mut child,
        &killed.join("runs/ambient-sigma-0.1/checkpoint/checkpoint.json"),
        100,
    );
    let train_time = |ckpt: &Path| -> f64 {
        // A kill during the checkpoint swap leaves the complete one at `checkpoint.old`.
        let mut file = ckpt.join("checkpoint.json");
        if !file.exists() {
            file = ckpt.with_extension("old").join("checkpoint.json");
        }
        let meta: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(file).unwrap()).unwrap();
        meta["train_time_s"]
            .as_f64()
            .expect("a checkpoint records its training time")
    };
    let runs_dir = killed.join("runs");
    let before_kill: Vec<f64> = ["filter", "cotrain-alpha-0.1", "ambient-sigma-0.1"]
        .iter()
        .map(|r| train_time(&runs_dir.join(r).join("checkpoint")))
        .collect();
    run_ok(&["sweep", "--config", s(&killed_cfg)]);
    // Every run's reported training time is its checkpoint's, which counts both sessions.
    let results: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(killed.join("results.json")).unwrap())
            .unwrap();
    for (k, run) in ["filter", "cotrain-alpha-0.1", "ambient-sigma-0.1"]
        .iter()
        .enumerate()
    {
        let reported = results["runs"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["name"] == *run)
            .unwrap()["train_wall_time_s"]
            .as_f64()
            .unwrap();
        let dir = runs_dir.join(run);
        let timing: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("train-time.json")).unwrap())
                .unwrap();
        assert_eq!(reported, train_time(&dir.join("checkpoint")), "{run}");
        assert_eq!(timing["wall_time_s"].as_f64(), Some(reported), "{run}");
        assert!(
            reported > before_kill[k],
            "{run}: {reported} s after the resume, {} s before the kill",
            before_kill[k]
        );
    }
    let swept = run_ok(&["sweep", "--config", s(&cfg(&reference))]);
    // With stderr a pipe, every checkpoint and snapshot step logs one progress line.
    let logged: Vec<usize> = String::from_utf8_lossy(&swept.stderr)
        .lines()
        .filter_map(|l| l.split_once("3 runs together (first loss shown): step "))
        .filter_map(|(_, r)| r.split_once("/300").and_then(|(n, _)| n.parse().ok()))
        .collect();
    let due: Vec<usize> = (1..=300).filter(|s| s % 25 == 0 || s % 70 == 0).collect();
    assert_eq!(logged, due);
    for run in ["filter", "cotrain-alpha-0.1", "ambient-sigma-0.1"] {
        let rows = |root: &Path| -> Vec<(usize, f64)> {
            std::fs::read_to_string(root.join("runs").join(run).join("loss.csv"))
                .unwrap()
                .lines()
                .skip(1)
                .map(|l| {
                    let mut f = l.split(',');
                    (
                        f.next().unwrap().parse().unwrap(),
                        f.next().unwrap().parse().unwrap(),
                    )
                })
                .collect()
        };
        let (a, b) = (rows(&killed), rows(&reference));
        assert_eq!(a.len(), 300, "{run}: one row per step");
        for ((sa, la), (sb, lb)) in a.iter().zip(&b) {
            assert_eq!(sa, sb);
            assert!(
                (la - lb).abs() <= 1e-5 * lb.abs(),
                "{run} step {sa}: {la} vs {lb}"
            );
        }
        let listed = |root: &Path| -> Vec<String> {
            let mut v: Vec<String> =
                std::fs::read_dir(root.join("runs").join(run).join("snapshots"))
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
        assert_eq!(listed(&killed), names, "{run}");
        assert_eq!(listed(&reference), names, "{run}");
    }
    common::assert_figures_close(
        &sweep_figures(&reference, None),
        &sweep_figures(&killed, None),
        1e-4,
        "figures",
    );
}

#[test]
fn an_annotated_ambient_run_trains_on_the_classifiers_per_sample_sigmas() {
    let _torch = common::torch_lock();
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("sweep");
    let cfg = tmp.path().join("sweep.toml");
    let write_cfg = |seed: u64| {
        std::fs::write(
            &cfg,
            format!(
                "out = \"{}\"\ncheckpoint_every = 5\n\
                 [data]\ndp = 6\ndq = 30\ndq_planner = \"native-rrt\"\n\
                 [eval]\nqueries = 8\nbest_of = 1\n\
                 [grid]\nfilter = false\ncotrain_alpha = []\nambient_sigma_tmin = [0.1]\n\
                 ablation_sigma_tmin = []\nambient_annotated = true\n\
                 [annotate]\nsteps = 30\nseed = {seed}\n\
                 [train]\nsteps = 10\nbatch_size = 8\n\
                 [train.model]\ndown_dims = [16, 32]\nstep_embed_dim = 16\n",
                s(&out)
            ),
        )
        .unwrap();
    };
    write_cfg(0);
    run_ok(&["sweep", "--config", s(&cfg)]);
    let ann = out.join("annotation");
    let summary = json(&ann.join("annotation.json"));
    let res = json(&out.join("results.json"));
    let run = res["runs"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["name"] == "ambient-annotated")
        .expect("the annotated run is reported")
        .clone();
    assert_eq!(run["method"], "ambient_annotated");
    // Its parameter is the classifier's σ_tmin for the whole of D_q.
    assert_eq!(run["parameter"], summary["sigma_tmin"]);
    let md = std::fs::read_to_string(out.join("results.md")).unwrap();
    assert!(
        md.contains("Ambient, per-sample σ_tmin (classifier)"),
        "{md}"
    );
    // It trained on the per-sample file, together with the swept Ambient run.
    let record = json(&out.join("runs/ambient-annotated/run.json"));
    assert_eq!(
        record["data"]["dq"][0]["annotations"].as_str().unwrap(),
        s(&ann.join("sigma.safetensors"))
    );
    let timing = json(&out.join("runs/ambient-annotated/train-time.json"));
    assert_eq!(timing["trained_together"], 2, "{timing}");
    // The sweep's annotation is `ambient annotate`'s with the same settings, bit for bit.
    let cli = tmp.path().join("cli-annotation");
    let data = out.join("data");
    run_ok(&[
        "annotate",
        "--dp",
        s(&data.join("dp")),
        "--dq",
        s(&data.join("dq")),
        "--steps",
        "30",
        "--out",
        s(&cli),
    ]);
    let cli_summary = json(&cli.join("annotation.json"));
    for key in ["t_min", "sigma_tmin", "final_bce", "dp", "dq"] {
        assert_eq!(summary[key], cli_summary[key], "{key}");
    }
    assert_eq!(
        std::fs::read(ann.join("sigma.safetensors")).unwrap(),
        std::fs::read(cli.join("sigma.safetensors")).unwrap()
    );
    // A rerun reads the annotation back; other classifier settings are refused, not
    // mixed with runs trained on the first annotation.
    let stamp = || {
        std::fs::metadata(ann.join("sigma.safetensors"))
            .unwrap()
            .modified()
            .unwrap()
    };
    let before = stamp();
    run_ok(&["sweep", "--config", s(&cfg)]);
    assert_eq!(stamp(), before, "the annotation was redone");
    write_cfg(1);
    run_err(
        &["sweep", "--config", s(&cfg)],
        &["annotation", "other datasets or classifier settings"],
    );
    assert_eq!(stamp(), before);
    // So is a setting the summary's headline fields do not show (noise draws per sample).
    let text = std::fs::read_to_string(&cfg).unwrap();
    std::fs::write(&cfg, text.replace("seed = 1\n", "seed = 0\ndraws = 2\n")).unwrap();
    run_err(
        &["sweep", "--config", s(&cfg)],
        &["annotation", "other datasets or classifier settings"],
    );
    assert_eq!(stamp(), before);
    // Bad classifier settings are refused by the one check that the sweep (before it
    // generates or trains anything) and `ambient annotate` share, naming field and value.
    let text = std::fs::read_to_string(&cfg).unwrap();
    let fresh = tmp.path().join("fresh");
    std::fs::write(
        &cfg,
        text.replace(s(&out), s(&fresh))
            .replace("[annotate]\n", "[annotate]\ntau = 0.5\n"),
    )
    .unwrap();
    run_err(
        &["sweep", "--config", s(&cfg)],
        &["annotate: tau = 0.5", "[0, 0.5)"],
    );
    assert!(
        !fresh.join("data").exists(),
        "the sweep generated data first"
    );
    run_err(
        &[
            "annotate",
            "--dp",
            s(&data.join("dp")),
            "--dq",
            s(&data.join("dq")),
            "--tau",
            "0.7",
            "--out",
            s(&tmp.path().join("bad-annotation")),
        ],
        &["tau = 0.7", "[0, 0.5)"],
    );
    assert!(!tmp.path().join("bad-annotation").exists());
}

/// `--snapshot-every` and `--select-queries` replace the config's cadence and validation
/// queries (the device kit's run.sh sets both from its deadline); `--select-queries` on a
/// config that selects no snapshots is an error naming the config.
#[test]
fn sweep_flags_replace_the_snapshot_cadence_and_the_validation_queries() {
    let _torch = common::torch_lock();
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("sweep");
    let plain = tmp.path().join("plain.toml");
    std::fs::write(&plain, tiny_sweep(&out, 4, true)).unwrap();
    run_err(
        &["sweep", "--config", s(&plain), "--select-queries", "3"],
        &["--select-queries 3", "plain.toml", "select_snapshot"],
    );
    let cfg = tmp.path().join("select.toml");
    std::fs::write(
        &cfg,
        tiny_sweep(&out, 4, true) + "[eval.select_snapshot]\nqueries = 20\nseed = 2\n",
    )
    .unwrap();
    // Without snapshots there is nothing to select: the config alone is refused …
    run_err(&["sweep", "--config", s(&cfg)], &["snapshot_every"]);
    // … and the flag supplies them.
    run_ok(&[
        "sweep",
        "--config",
        s(&cfg),
        "--only",
        "filter",
        "--snapshot-every",
        "2",
        "--select-queries",
        "3",
    ]);
    let res = json(&out.join("results.json"));
    assert_eq!(res["config"]["snapshot_every"], 2, "{}", res["config"]);
    assert_eq!(res["config"]["eval"]["select_snapshot"]["queries"], 3);
    let snaps = res["runs"][0]["snapshots"].as_array().unwrap();
    let steps: Vec<u64> = snaps.iter().map(|x| x["step"].as_u64().unwrap()).collect();
    assert_eq!(steps, [2, 4], "{snaps:?}");
    let csv = std::fs::read_to_string(out.join("runs/filter/snapshots.csv")).unwrap();
    assert_eq!(
        csv.lines().count(),
        3,
        "a header and one row per snapshot: {csv}"
    );
}
