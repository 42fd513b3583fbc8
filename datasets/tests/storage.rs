//! Shards, manifests and the loader: bit-exact round trips, determinism across thread
//! counts, resumption, and clear errors on bad input.

use std::path::Path;

use ambient_datasets::generate::{generate_dataset, CommonConfig, DatasetSpec, NativeSolver};
use ambient_datasets::manifest::{GeneratorInfo, Manifest};
use ambient_datasets::shard::ShardData;
use ambient_datasets::{Dataset, DatasetError};
use ambient_planners::prelude::*;
use ambient_scenes::{Maze, MazeConfig};

fn common(shard_size: usize) -> CommonConfig {
    CommonConfig {
        shard_size,
        ..CommonConfig::default()
    }
}

fn native_dq(
    dir: &Path,
    maze: &Maze,
    count: usize,
    c: &CommonConfig,
) -> Result<Manifest, DatasetError> {
    let spec = DatasetSpec {
        name: "dq",
        count,
        generator: GeneratorInfo {
            name: "rrt".into(),
            backend: "native".into(),
            params: serde_json::json!({ "range": 0.3 }),
        },
        common: c,
    };
    let solver = NativeSolver {
        maze,
        planner: Box::new(Rrt::new(RrtConfig {
            range: 0.3,
            goal_bias: 0.05,
        })),
        termination: Termination::default(),
        v_max: c.v_max,
        horizon: c.horizon,
    };
    generate_dataset(dir, maze, &spec, &solver, false)
}

fn shard_bytes(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().ends_with(".safetensors"))
        .map(|e| {
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

#[test]
fn shards_round_trip_bit_identically() {
    let mut data = ShardData::new(3, 2);
    data.push(7, &[0.1, 0.2, 0.3, 0.4, 1.0 / 3.0, 1e-7], 2.5);
    data.push(9, &[4.9, 4.8, 1.0, 2.0, 3.0, 4.0], 0.125);
    let bytes = data.to_bytes();
    let back = ShardData::from_bytes(&bytes, 3, 2, "x".as_ref()).unwrap();
    assert_eq!(back, data);
    assert_eq!(back.to_bytes(), bytes);
    assert_eq!(back.start, vec![0.1f32, 0.2, 4.9, 4.8]);
    assert_eq!(back.goal, vec![1.0f32 / 3.0, 1e-7, 3.0, 4.0]);
    assert_eq!(back.query_index, vec![7, 9]);
}

#[test]
fn same_seed_gives_byte_identical_shards_for_any_thread_count() {
    let maze = Maze::default_maze();
    let c = common(40);
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| native_dq(a.path(), &maze, 100, &c))
        .unwrap();
    rayon::ThreadPoolBuilder::new()
        .num_threads(4)
        .build()
        .unwrap()
        .install(|| native_dq(b.path(), &maze, 100, &c))
        .unwrap();
    let (sa, sb) = (shard_bytes(a.path()), shard_bytes(b.path()));
    assert_eq!(sa.len(), 3);
    assert_eq!(sa, sb);

    let ds = Dataset::open(a.path()).unwrap();
    assert_eq!(ds.len(), 100);
    for s in ds.iter() {
        assert_eq!(&s.plan[..2], s.start);
        assert_eq!(&s.plan[s.plan.len() - 2..], s.goal);
        assert_eq!(s.query_index, s.index as i64);
        assert!(s.duration > 0.0);
    }
    let bounds = ds.bounds();
    assert!(bounds.lower.iter().all(|&v| v >= 0.15 - 1e-6));
    assert!(bounds.upper.iter().all(|&v| v <= 4.85 + 1e-6));

    // Another seed gives other data.
    let other = tempfile::tempdir().unwrap();
    native_dq(
        other.path(),
        &maze,
        100,
        &CommonConfig {
            seed: 1,
            ..c.clone()
        },
    )
    .unwrap();
    assert_ne!(shard_bytes(other.path()), sa);
}

#[test]
fn an_interrupted_run_resumes_to_the_same_bytes() {
    let maze = Maze::default_maze();
    let c = common(30);
    let full = tempfile::tempdir().unwrap();
    native_dq(full.path(), &maze, 90, &c).unwrap();

    // Make the state a kill after shard 1 leaves: manifest lists one shard, a stray
    // temporary file exists, and shard 2 was never written.
    let part = tempfile::tempdir().unwrap();
    native_dq(part.path(), &maze, 90, &c).unwrap();
    let mpath = part.path().join("manifest.json");
    let mut m = Manifest::load(&mpath).unwrap();
    m.shards.truncate(1);
    m.complete = false;
    m.save(&mpath).unwrap();
    std::fs::remove_file(part.path().join("shard-00002.safetensors")).unwrap();
    std::fs::write(
        part.path().join(".shard-00001.safetensors.tmp-1"),
        b"partial",
    )
    .unwrap();
    assert!(matches!(
        Dataset::open(part.path()),
        Err(DatasetError::Incomplete {
            done: 1,
            total: 3,
            ..
        })
    ));

    let resumed = native_dq(part.path(), &maze, 90, &c).unwrap();
    assert!(resumed.complete);
    assert_eq!(
        resumed.shards,
        Manifest::load(&full.path().join("manifest.json"))
            .unwrap()
            .shards
    );
    let sb: Vec<_> = shard_bytes(part.path());
    assert_eq!(sb, shard_bytes(full.path()));

    // Resuming with other parameters is refused, naming the field.
    let e = native_dq(part.path(), &maze, 91, &c)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("counts.requested") && e.contains("90") && e.contains("91"),
        "{e}"
    );
    let other = Maze::generate(&MazeConfig {
        seed: 5,
        ..MazeConfig::default()
    })
    .unwrap();
    let e = native_dq(part.path(), &other, 90, &c)
        .unwrap_err()
        .to_string();
    assert!(e.contains("scene.hash"), "{e}");
}

#[test]
fn bad_datasets_give_errors_naming_the_file_and_problem() {
    let maze = Maze::default_maze();
    let c = common(20);
    let dir = tempfile::tempdir().unwrap();
    native_dq(dir.path(), &maze, 40, &c).unwrap();
    let copy = |name: &str| {
        let d = dir.path().parent().unwrap().join(format!(
            "{}-{name}",
            dir.path().file_name().unwrap().to_string_lossy()
        ));
        std::fs::create_dir_all(&d).unwrap();
        for e in std::fs::read_dir(dir.path()).unwrap().flatten() {
            std::fs::copy(e.path(), d.join(e.file_name())).unwrap();
        }
        d
    };

    let missing = dir.path().join("nothing-here");
    let e = Dataset::open(&missing).unwrap_err().to_string();
    assert!(
        e.contains("nothing-here") && e.contains("manifest.json"),
        "{e}"
    );

    let d = copy("corrupt-shard");
    std::fs::write(d.join("shard-00001.safetensors"), b"\x10\x00\x00garbage").unwrap();
    let e = Dataset::open(&d).unwrap_err().to_string();
    assert!(
        e.contains("shard-00001.safetensors") && e.contains("not a readable safetensors"),
        "{e}"
    );

    // A well-formed shard with a wrong shape, checksum updated so only the shape is wrong.
    let d = copy("wrong-shape");
    let mut bad = ShardData::new(32, 2);
    bad.push(0, &vec![1.0; 64], 1.0);
    let bytes = bad.to_bytes();
    std::fs::write(d.join("shard-00000.safetensors"), &bytes).unwrap();
    let mpath = d.join("manifest.json");
    let mut m = Manifest::load(&mpath).unwrap();
    m.shards[0].sha256 = ambient_datasets::shard::sha256_hex(&bytes);
    m.save(&mpath).unwrap();
    let e = Dataset::open(&d).unwrap_err().to_string();
    assert!(
        e.contains("shard-00000.safetensors") && e.contains("`plan`"),
        "{e}"
    );
    assert!(e.contains("[1, 32, 2]") && e.contains("[1, 64, 2]"), "{e}");

    let d = copy("other-scene");
    let other = Maze::generate(&MazeConfig {
        seed: 9,
        ..MazeConfig::default()
    })
    .unwrap();
    other.save(&d.join("scene.json")).unwrap();
    let e = Dataset::open(&d).unwrap_err().to_string();
    assert!(
        e.contains("manifest is for scene") && e.contains("scene.json"),
        "{e}"
    );

    let d = copy("bad-manifest");
    std::fs::write(d.join("manifest.json"), "{\"format\": 3}").unwrap();
    let e = Dataset::open(&d).unwrap_err().to_string();
    assert!(
        e.contains("manifest.json") && e.contains("not a valid manifest"),
        "{e}"
    );

    let d = copy("tampered");
    let p = d.join("shard-00001.safetensors");
    let mut b = std::fs::read(&p).unwrap();
    let last = b.len() - 1;
    b[last] ^= 1;
    std::fs::write(&p, b).unwrap();
    let e = Dataset::open(&d).unwrap_err().to_string();
    assert!(
        e.contains("shard-00001.safetensors") && e.contains("checksum"),
        "{e}"
    );
}

#[test]
fn datasets_from_different_scenes_are_incompatible() {
    let c = common(50);
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    native_dq(a.path(), &Maze::default_maze(), 10, &c).unwrap();
    let other = Maze::generate(&MazeConfig {
        seed: 2,
        ..MazeConfig::default()
    })
    .unwrap();
    native_dq(b.path(), &other, 10, &c).unwrap();
    let (da, db) = (
        Dataset::open(a.path()).unwrap(),
        Dataset::open(b.path()).unwrap(),
    );
    assert!(da.check_compatible(&da).is_ok());
    let e = da.check_compatible(&db).unwrap_err().to_string();
    assert!(e.contains("manifest is for scene"), "{e}");
}
