//! `ambient distill` end to end: students of the shipped planners (a full-plan arm
//! planner and a closed-loop maze chunk policy) are ordinary checkpoints that record
//! their teacher, plan, evaluate and open in the viewer; a distillation killed mid-way
//! resumes to the very weights of an uninterrupted one; bad settings are one clear error.

mod common;

use common::{ambient, run_err, run_ok, s};
use std::path::{Path, PathBuf};

fn model(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("models")
        .join(name)
}

/// Borrowed arguments for [`run_ok`] and friends.
fn refs(v: &[String]) -> Vec<&str> {
    v.iter().map(String::as_str).collect()
}

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

#[test]
fn an_arm_student_records_its_teacher_and_plans_through_eval_and_view() {
    let _torch = common::torch_lock();
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("student");
    let teacher = model("shelf-ambient");
    run_ok(&[
        "distill",
        "--teacher",
        s(&teacher),
        "--out",
        s(&out),
        "--pairs",
        "24",
        "--steps",
        "3",
        "--batch-size",
        "8",
    ]);
    let ckpt = out.join("checkpoint");
    let meta = json(&ckpt.join("checkpoint.json"));
    let teacher_meta = json(&teacher.join("checkpoint.json"));
    assert_eq!(meta["step"], 3);
    assert_eq!(meta["distillation"]["teacher"], s(&teacher));
    assert_eq!(meta["distillation"]["teacher_step"], teacher_meta["step"]);
    assert_eq!(
        meta["distillation"]["teacher_sampler"],
        teacher_meta["config"]["sampler"]
    );
    assert_eq!(meta["distillation"]["config"]["calls"], 2, "the default");
    assert_eq!(meta["distillation"]["config"]["acceleration_weight"], 100.0);
    assert_eq!(
        meta["distillation"]["conditions"]["kind"],
        "held_out_queries"
    );
    // One call at t = 99 and one pass at t = 0; the teacher's network, normaliser and
    // inpainting.
    assert_eq!(meta["config"]["sampler"]["steps"], 1);
    assert_eq!(meta["config"]["sampler"]["final_passes"], 1);
    assert_eq!(meta["config"]["sampler"]["grid"], "trailing");
    for field in ["model", "inpaint_endpoints", "prediction", "policy"] {
        assert_eq!(
            meta["config"][field], teacher_meta["config"][field],
            "{field}"
        );
    }
    assert_eq!(meta["normalizer"], teacher_meta["normalizer"]);
    assert_eq!(
        meta["provenance"]["datasets"], teacher_meta["provenance"]["datasets"],
        "the student keeps the teacher's scene hashes"
    );
    let pairs = json(&out.join("teacher-pairs.json"));
    assert_eq!(pairs["pairs"], 24);
    common::no_temporaries(&out);
    common::no_temporaries(&ckpt);
    // An ordinary checkpoint: evaluated (scene hash checked) and drawn.
    let eval = tmp.path().join("eval");
    run_ok(&[
        "eval",
        "--checkpoint",
        s(&ckpt),
        "--queries",
        "4",
        "--best-of",
        "3",
        "--seed",
        "1",
        "--out",
        s(&eval),
    ]);
    let report = json(&eval.join("eval.json"));
    assert_eq!(report["metrics"]["count"], 4);
    assert_eq!(report["scene"]["kind"], "arm");
    let page = tmp.path().join("student.html");
    run_ok(&["view", "--eval", s(&eval), "--html", s(&page)]);
    assert!(page.metadata().unwrap().len() > 10_000);
}

#[test]
fn a_closed_loop_student_killed_mid_way_resumes_to_the_uninterrupted_weights() {
    let _torch = common::torch_lock();
    let tmp = tempfile::tempdir().unwrap();
    let teacher = model("maze-closed-loop-ambient");
    let args = |out: &Path| -> Vec<String> {
        [
            "distill",
            "--teacher",
            s(&teacher),
            "--out",
            s(out),
            "--calls",
            "2",
            "--pairs",
            "48",
            "--steps",
            "12",
            "--batch-size",
            "8",
            "--checkpoint-every",
            "1",
        ]
        .iter()
        .map(|a| a.to_string())
        .collect()
    };
    let whole = tmp.path().join("whole");
    let a = args(&whole);
    run_ok(&refs(&a));
    let killed = tmp.path().join("killed");
    let a = args(&killed);
    let mut child = ambient(&refs(&a))
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    common::kill_at_checkpoint_step(&mut child, &killed.join("checkpoint/checkpoint.json"), 4);
    let mut a = args(&killed);
    a.push("--resume".into());
    run_ok(&refs(&a));
    let bytes = |d: &Path, f: &str| std::fs::read(d.join("checkpoint").join(f)).unwrap();
    for f in [
        "ema.safetensors",
        "model.safetensors",
        "optimizer.safetensors",
    ] {
        assert!(
            bytes(&whole, f) == bytes(&killed, f),
            "{f} differs after the resume"
        );
    }
    assert_eq!(
        std::fs::read_to_string(whole.join("loss.csv")).unwrap(),
        std::fs::read_to_string(killed.join("loss.csv")).unwrap(),
        "the loss log of the resumed run"
    );
    let meta = json(&whole.join("checkpoint/checkpoint.json"));
    assert_eq!(
        meta["distillation"]["conditions"]["kind"],
        "teacher_rollouts"
    );
    assert_eq!(meta["config"]["sampler"]["steps"], 1);
    assert_eq!(meta["config"]["sampler"]["final_passes"], 1);
    // The student rolls out closed loop and plans one query.
    let eval = tmp.path().join("eval");
    run_ok(&[
        "eval",
        "--checkpoint",
        s(&whole.join("checkpoint")),
        "--queries",
        "3",
        "--seed",
        "1",
        "--out",
        s(&eval),
    ]);
    assert_eq!(json(&eval.join("eval.json"))["metrics"]["count"], 3);
    let plans = tmp.path().join("plans.safetensors");
    run_ok(&[
        "plan",
        "--checkpoint",
        s(&whole.join("checkpoint")),
        "--start",
        "0.5,0.5",
        "--goal",
        "4.5,4.5",
        "--out",
        s(&plans),
    ]);
    assert!(plans.exists());
    // Resuming with other settings is refused, naming them.
    let mut a = args(&killed);
    a.extend(["--resume".into(), "--lr".into(), "0.01".into()]);
    run_err(&refs(&a), &["asked to resume with", "lr: 0.01"]);
}

#[test]
fn bad_distillation_settings_are_one_clear_error() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("x");
    let (teacher, missing) = (model("shelf-ambient"), tmp.path().join("none"));
    for (teacher, extra, needles) in [
        (&teacher, ["--calls", "3"], ["calls = 3", "1 or 2"]),
        (&teacher, ["--pairs", "0"], ["pairs = 0", "at least 1"]),
        (
            &missing,
            ["--steps", "1"],
            ["checkpoint.json is missing", "none"],
        ),
    ] {
        let mut args = vec!["distill", "--teacher", s(teacher), "--out", s(&out)];
        args.extend(extra);
        run_err(&args, &needles);
    }
}
