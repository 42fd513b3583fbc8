//! The viewer reads files: it builds, with its dev-dependencies, without linking Python.
//!
//! `cargo tree` resolves the features a crate asks for on its own, which is what a user
//! depending on `ambient-viewer` gets; `ambient-eval`, which calls OMPL in-process, is the
//! control that shows the query does see pyo3 where it is linked.

use std::process::Command;

/// The package names in `package`'s dependency tree (normal, build and dev edges).
fn dependency_names(package: &str) -> Vec<String> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let manifest = concat!(env!("CARGO_MANIFEST_DIR"), "/../Cargo.toml");
    let out = Command::new(cargo)
        .args([
            "tree",
            "--locked",
            "--manifest-path",
            manifest,
            "-p",
            package,
        ])
        .args(["-e", "normal,build,dev", "--prefix", "none", "-f", "{p}"])
        .output()
        .expect("cargo runs");
    assert!(
        out.status.success(),
        "cargo tree -p {package} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(|l| l.split_whitespace().next().map(str::to_owned))
        .collect()
}

#[test]
fn the_viewer_links_no_python() {
    let viewer = dependency_names("ambient-viewer");
    // The crates it reads through are in the tree, built without their `python` feature.
    for needed in ["ambient-planners", "ambient-datasets", "ambient-scenes"] {
        assert!(
            viewer.iter().any(|n| n == needed),
            "{needed} not in the viewer's tree"
        );
    }
    let python: Vec<&String> = viewer.iter().filter(|n| n.starts_with("pyo3")).collect();
    assert!(python.is_empty(), "the viewer's tree has {python:?}");

    let eval = dependency_names("ambient-eval");
    assert!(
        eval.iter().any(|n| n == "pyo3"),
        "control: ambient-eval links pyo3 through the OMPL bridge, yet cargo tree shows none"
    );
}
