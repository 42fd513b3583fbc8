//! Every single-file writer of the CLI, made to fail at its write (a folder in the way
//! of the output): one error line naming the output, the folder untouched, and no
//! temporary file left beside it.

mod common;
use common::{no_temporaries, run_err, run_ok, s};

#[test]
fn writers_blocked_by_a_folder_fail_cleanly() {
    let tmp = tempfile::tempdir().unwrap();
    let good = tmp.path().join("good");
    std::fs::create_dir_all(&good).unwrap();
    let shelf = good.join("shelf.json");
    run_ok(&["scene", "shelf", "--out", s(&shelf)]);
    let configs = good.join("configs.json");
    std::fs::write(&configs, "[[0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]]").unwrap();
    let data = good.join("data");
    run_ok(&[
        "generate",
        "shelf",
        "--out",
        s(&data),
        "--dp",
        "1",
        "--dq",
        "2",
    ]);
    let queries = good.join("queries.json");
    run_ok(&[
        "queries",
        "--scene",
        s(&shelf),
        "--n",
        "1",
        "--seed",
        "2",
        "--out",
        s(&queries),
    ]);

    let out_dir = tmp.path().join("out");
    std::fs::create_dir_all(&out_dir).unwrap();
    let cases: Vec<(&str, Vec<String>)> = vec![
        ("maze.json", vec!["scene".into(), "maze".into()]),
        ("shelf.json", vec!["scene".into(), "shelf".into()]),
        (
            "queries.json",
            ["queries", "--scene", s(&shelf), "--n", "1"]
                .map(String::from)
                .to_vec(),
        ),
        (
            "collide.json",
            ["collide", "--scene", s(&shelf), "--configs", s(&configs)]
                .map(String::from)
                .to_vec(),
        ),
        (
            "plan.json",
            [
                "plan-classical",
                "--scene",
                s(&shelf),
                "--queries",
                s(&queries),
            ]
            .map(String::from)
            .to_vec(),
        ),
        (
            "joints.svg",
            ["dataset", "plot", s(&data.join("dp")), s(&data.join("dq"))]
                .map(String::from)
                .to_vec(),
        ),
        (
            "results.json",
            ["trajopt", "--scene", s(&shelf), "--queries", s(&queries)]
                .map(String::from)
                .to_vec(),
        ),
        (
            "eval.json",
            [
                "eval",
                "--planner",
                "native-rrt-connect",
                "--scene",
                s(&shelf),
                "--queries",
                "2",
            ]
            .map(String::from)
            .to_vec(),
        ),
        (
            "psd.svg",
            ["psd", s(&data.join("dp")), s(&data.join("dq"))]
                .map(String::from)
                .to_vec(),
        ),
    ];
    for (name, mut args) in cases {
        let target = out_dir.join(name);
        std::fs::create_dir_all(target.join("inside")).unwrap();
        // trajopt and eval write a folder: the file inside it is blocked.
        let out = match name {
            "results.json" | "eval.json" => out_dir.clone(),
            _ => target.clone(),
        };
        args.extend(["--out".to_string(), s(&out).to_string()]);
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        run_err(&refs, &[name]);
        assert!(
            target.join("inside").is_dir(),
            "{name}: the folder in the way was touched"
        );
        no_temporaries(&out_dir);
    }
}

/// A folder named `name` inside a fresh `dir/case`, returned with the case folder.
fn blocked(
    dir: &std::path::Path,
    case: &str,
    name: &str,
) -> (std::path::PathBuf, std::path::PathBuf) {
    let out = dir.join(case);
    std::fs::create_dir_all(out.join(name).join("inside")).unwrap();
    (out.clone(), out.join(name))
}

#[test]
fn annotations_loss_log_and_bench_reports_blocked_by_a_folder_fail_cleanly() {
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
    let (dp, dq) = (data.join("dp"), data.join("dq"));

    // `annotate` writes four files; the per-sample σ file, which training reads, comes
    // last, so a failure at any earlier file leaves no annotation to train on.
    for name in [
        "annotation.json",
        "curve.csv",
        "curve.svg",
        "sigma.safetensors",
    ] {
        let (out, folder) = blocked(tmp.path(), &format!("ann-{name}"), name);
        run_err(
            &[
                "annotate",
                "--dp",
                s(&dp),
                "--dq",
                s(&dq),
                "--steps",
                "5",
                "--out",
                s(&out),
            ],
            &[name],
        );
        assert!(folder.join("inside").is_dir(), "{name}: folder touched");
        if name != "sigma.safetensors" {
            assert!(!out.join("sigma.safetensors").exists(), "{name}: σ written");
        }
        no_temporaries(&out);
    }

    // Training with its loss log blocked fails before a checkpoint is written.
    let (run, folder) = blocked(tmp.path(), "run", "loss.csv");
    let cfg = tmp.path().join("run.toml");
    std::fs::write(
        &cfg,
        format!(
            "out = \"{}\"\n[data]\ndp = [\"{}\"]\ndq = [{{ dir = \"{}\" }}]\n\
             [train]\nsteps = 2\nbatch_size = 8\n\
             [train.model]\ndown_dims = [16, 32]\nstep_embed_dim = 16\n",
            s(&run),
            s(&dp),
            s(&dq)
        ),
    )
    .unwrap();
    run_err(&["train", "--config", s(&cfg)], &["loss.csv"]);
    assert!(folder.join("inside").is_dir());
    assert!(!run.join("checkpoint").exists(), "a checkpoint was written");
    no_temporaries(&run);

    // The benchmarks' JSON reports.
    let benches: [(&str, &[&str]); 3] = [
        (
            "arm-collision.json",
            &[
                "bench",
                "arm-collision",
                "--per-scene",
                "5",
                "--repeats",
                "1",
            ],
        ),
        (
            "ik.json",
            &["bench", "ik", "--per-class", "1", "--native-only"],
        ),
        (
            "fuzz.json",
            &["bench", "fuzz", "--inputs", "2", "--targets", "maze-scene"],
        ),
    ];
    for (name, args) in benches {
        let (out, folder) = blocked(tmp.path(), "bench", name);
        let mut args = args.to_vec();
        args.extend(["--out", s(&folder)]);
        run_err(&args, &[name]);
        assert!(folder.join("inside").is_dir(), "{name}: folder touched");
        no_temporaries(&out);
    }
}
