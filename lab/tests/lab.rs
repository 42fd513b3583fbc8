//! The lab's benchmarks as library calls: typed reports, named errors, JSON on disk.

use ambient_lab::bench::{nearest, stats};
use ambient_lab::fuzz::{self, FuzzConfig};
use ambient_lab::{write_json, LabError};

#[test]
fn nearest_times_both_structures_on_every_tree() {
    let report = nearest::run(&nearest::NearestConfig {
        queries: 50,
        sizes: vec![10, 40],
    });
    // Two dimensions × two spreads × two sizes, in that order.
    let shape: Vec<(usize, f64, usize)> = report
        .rows
        .iter()
        .map(|r| (r.dim, r.spread, r.points))
        .collect();
    assert_eq!(
        shape,
        vec![
            (2, 0.3, 10),
            (2, 0.3, 40),
            (2, 1.0, 10),
            (2, 1.0, 40),
            (7, 0.3, 10),
            (7, 0.3, 40),
            (7, 1.0, 10),
            (7, 1.0, 40)
        ]
    );
    assert!(report
        .rows
        .iter()
        .all(|r| r.kd_tree_ns > 0.0 && r.linear_ns > 0.0));
    // The table has a header, a rule and one line per tree.
    assert_eq!(report.markdown().lines().count(), 2 + 8);
}

#[test]
fn statistics_match_their_definitions() {
    let mut v = vec![5.0, 1.0, 4.0, 2.0, 3.0];
    assert_eq!(stats::percentile(&mut v, 0.5), 3.0);
    assert_eq!(stats::percentile(&mut v, 0.9), 5.0); // rank round(4 × 0.9) = 4
    assert_eq!(stats::median(&mut [2.0, 1.0]), 1.5);
    assert!(stats::median(&mut []).is_nan());
}

#[test]
fn fuzzing_one_reader_counts_every_input_and_is_deterministic() {
    let config = FuzzConfig {
        inputs: 40,
        seed: 7,
        targets: vec!["maze-scene".into()],
        ..FuzzConfig::default()
    };
    let seen = std::sync::Mutex::new(Vec::new());
    let a = fuzz::run(&config, &|r| seen.lock().unwrap().push(r.target.clone())).unwrap();
    assert_eq!(*seen.lock().unwrap(), vec!["maze-scene".to_string()]);
    let r = &a.targets[0];
    assert_eq!(r.inputs, 40);
    assert_eq!(
        r.accepted + r.rejected_clearly + r.rejected_unclearly + r.panics,
        40
    );
    assert_eq!(a.failures(), (r.panics, r.rejected_unclearly));
    let b = fuzz::run(&config, &|_| {}).unwrap();
    let counts = |r: &fuzz::TargetReport| {
        (
            r.accepted,
            r.rejected_clearly,
            r.rejected_unclearly,
            r.panics,
        )
    };
    assert_eq!(
        counts(&a.targets[0]),
        counts(&b.targets[0]),
        "same seed, same outcomes"
    );
}

#[test]
fn bad_fuzz_settings_are_named_errors() {
    let unknown = fuzz::run(
        &FuzzConfig {
            targets: vec!["no-such-reader".into()],
            ..FuzzConfig::default()
        },
        &|_| {},
    )
    .unwrap_err();
    assert!(matches!(unknown, LabError::Config(_)));
    let text = unknown.to_string();
    assert!(
        text.contains("no-such-reader") && text.contains("maze-scene"),
        "{text}"
    );
    let jobs = fuzz::run(
        &FuzzConfig {
            jobs: 0,
            ..FuzzConfig::default()
        },
        &|_| {},
    )
    .unwrap_err();
    assert!(jobs.to_string().contains("--jobs"), "{jobs}");
}

#[test]
fn reports_are_written_whole_and_a_blocked_path_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("deep/er/report.json");
    write_json(&path, &serde_json::json!({"rows": [1, 2]})).unwrap();
    let back: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    assert_eq!(back["rows"][1], 2);
    // A folder where the file should go: an error naming the file, the folder intact.
    let blocked = dir.path().join("blocked.json");
    std::fs::create_dir(&blocked).unwrap();
    let err = write_json(&blocked, &1).unwrap_err();
    assert!(err.to_string().contains("blocked.json"), "{err}");
    assert!(blocked.is_dir());
}
