//! `ambient collide`: collision flags and signed distances of many arm configurations.

use anyhow::Result;
use clap::Args;
use serde::Serialize;
use std::path::PathBuf;

use ambient_scenes::arm::files::{load_configs, write_json_atomic};
use ambient_scenes::arm::{ArmScene, BatchChecker};

#[derive(Args)]
pub struct CollideArgs {
    /// Arm scene file.
    #[arg(long)]
    scene: PathBuf,
    /// JSON array of configurations, each 7 joint values in radians.
    #[arg(long)]
    configs: PathBuf,
    /// Output JSON: {"free": [bool], "signed_distance": [m], "within_limits": [bool]}.
    #[arg(long)]
    out: PathBuf,
}

#[derive(Serialize)]
struct Output {
    scene: String,
    scene_hash: String,
    /// Collision-free (environment and enabled self pairs); limits not included.
    free: Vec<bool>,
    /// Minimum signed distance (m): negative is the deepest penetration.
    signed_distance: Vec<f64>,
    within_limits: Vec<bool>,
}

pub fn run(a: CollideArgs) -> Result<()> {
    let scene = ArmScene::load(&a.scene)?;
    let configs = load_configs(&a.configs, scene.robot())?;
    let checker = scene.checker();
    let batch = BatchChecker::new(checker);
    // The f64 distance decides exactly; the batched flags agree with it except within
    // f32 rounding of contact, where the exact answer is kept.
    let signed_distance: Vec<f64> = configs.iter().map(|q| checker.signed_distance(q)).collect();
    let fast = batch.is_free_many(&configs);
    let free = configs
        .iter()
        .zip(&fast)
        .zip(&signed_distance)
        .map(|((q, &f), &d)| {
            if d.abs() < 1e-4 {
                checker.is_free(q)
            } else {
                f
            }
        })
        .collect();
    let out = Output {
        scene: scene.name().into(),
        scene_hash: scene.content_hash().into(),
        free,
        signed_distance,
        within_limits: configs
            .iter()
            .map(|q| scene.robot().within_limits(q))
            .collect(),
    };
    super::ensure_parent(&a.out)?;
    write_json_atomic(&a.out, &out)?;
    let n_free = out.free.iter().filter(|f| **f).count();
    println!(
        "{}: {} of {} configurations free",
        a.out.display(),
        n_free,
        configs.len()
    );
    Ok(())
}
