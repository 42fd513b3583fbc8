//! Every config shipped in `configs/` reads as the config its command takes (a sweep's
//! when it has a `[grid]`, a training run's otherwise), so a renamed or misspelt field
//! in one of them fails here rather than when a researcher runs it.

use ambient_eval::harness::{read_config, RunConfig, SweepConfig};

#[test]
fn every_shipped_config_reads() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs");
    let mut read = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("toml") {
            continue;
        }
        let text = std::fs::read_to_string(&path).unwrap();
        let is_sweep = text.lines().any(|l| l.trim() == "[grid]");
        let outcome = if is_sweep {
            read_config::<SweepConfig>(&path).map(|_| ())
        } else {
            read_config::<RunConfig>(&path).map(|_| ())
        };
        if let Err(e) = outcome {
            panic!("{e}");
        }
        read += 1;
    }
    // The sweeps and runs docs/RESULTS.md cites (28 when this test was written).
    assert!(read >= 28, "only {read} configs in {}", dir.display());
}
