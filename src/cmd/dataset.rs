//! `ambient dataset info|plot`.

use anyhow::{Context, Result};
use clap::{Args, Subcommand};
use std::path::PathBuf;

use ambient_datasets::loader::DatasetScene;
use ambient_datasets::plot::{plot_datasets, plot_joint_datasets};
use ambient_datasets::Dataset;

#[derive(Subcommand)]
pub enum DatasetCommand {
    /// Print a dataset's manifest summary and plan statistics.
    Info(InfoArgs),
    /// Draw a sample of plans from one or more datasets (one panel each): over the maze,
    /// or as joint trajectories for the arm.
    Plot(PlotArgs),
}

#[derive(Args)]
pub struct InfoArgs {
    /// Dataset folder (holding manifest.json).
    dir: PathBuf,
}

#[derive(Args)]
pub struct PlotArgs {
    /// Dataset folders, drawn side by side; all must share one scene.
    #[arg(required = true)]
    dirs: Vec<PathBuf>,
    /// Output SVG.
    #[arg(long)]
    out: PathBuf,
    /// Plans drawn per dataset.
    #[arg(long, default_value_t = 20)]
    n: usize,
}

/// Mean, median and 90th percentile.
fn summary(mut v: Vec<f64>) -> (f64, f64, f64) {
    if v.is_empty() {
        return (f64::NAN, f64::NAN, f64::NAN);
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    (mean, v[v.len() / 2], v[(v.len() * 9 / 10).min(v.len() - 1)])
}

/// Printable summary of a dataset.
pub fn describe(ds: &Dataset) -> String {
    let m = ds.manifest();
    let d = ds.dof();
    let lengths: Vec<f64> = ds
        .iter()
        .map(|s| {
            s.plan
                .chunks_exact(d)
                .collect::<Vec<_>>()
                .windows(2)
                .map(|w| {
                    w[0].iter()
                        .zip(w[1])
                        .map(|(a, b)| ((a - b) as f64).powi(2))
                        .sum::<f64>()
                        .sqrt()
                })
                .sum()
        })
        .collect();
    let durations: Vec<f64> = ds.iter().map(|s| s.duration as f64).collect();
    let (lm, lmed, l90) = summary(lengths);
    let (dm, dmed, d90) = summary(durations);
    let b = ds.bounds();
    let unit = match ds.scene() {
        DatasetScene::Maze(_) => "m",
        DatasetScene::Arm(_) => "rad",
    };
    let mut classes = String::new();
    if !m.target_classes.is_empty() {
        let mut count = vec![[0usize; 2]; m.target_classes.len()];
        for c in ds.iter().filter_map(|s| s.classes) {
            for (end, &k) in c.iter().enumerate() {
                if let Some(row) = count.get_mut(k as usize) {
                    row[end] += 1;
                }
            }
        }
        classes = m
            .target_classes
            .iter()
            .zip(&count)
            .map(|(name, [s, g])| format!("\nclass       {name}: {s} starts, {g} goals"))
            .collect();
    }
    format!(
        "dataset     {}\n\
         name        {}\n\
         scene       {} ({})\n\
         generator   {} ({})\n\
         seed        {}\n\
         samples     {} of {} requested, {} failed attempts, {} empty slots\n\
         plans       [{}, {}, {}] (N, H, dof), {} shards\n\
         length ({})  mean {:.3}, median {:.3}, p90 {:.3}\n\
         duration (s) mean {:.3}, median {:.3}, p90 {:.3}\n\
         bounds      {:?} .. {:?}\n\
         created     {} by {}{}",
        ds.dir().display(),
        m.name,
        m.scene.name,
        m.scene.hash,
        m.generator.name,
        m.generator.backend,
        m.seed,
        m.counts.succeeded,
        m.counts.requested,
        m.counts.failed_attempts,
        m.counts.failed_slots,
        ds.len(),
        ds.horizon(),
        d,
        m.shards.len(),
        unit,
        lm,
        lmed,
        l90,
        dm,
        dmed,
        d90,
        b.lower,
        b.upper,
        m.created,
        m.tool_version,
        classes
    )
}

pub fn run(c: DatasetCommand) -> Result<()> {
    match c {
        DatasetCommand::Info(a) => {
            let ds = Dataset::open(&a.dir)?;
            println!("{}", describe(&ds));
            Ok(())
        }
        DatasetCommand::Plot(a) => {
            let sets = a
                .dirs
                .iter()
                .map(|d| Dataset::open(d))
                .collect::<Result<Vec<_>, _>>()?;
            for s in &sets[1..] {
                sets[0].check_compatible(s)?;
            }
            super::ensure_parent(&a.out)?;
            let refs: Vec<&Dataset> = sets.iter().collect();
            match sets[0].scene() {
                DatasetScene::Maze(maze) => plot_datasets(maze, &refs, a.n, &a.out),
                DatasetScene::Arm(arm) => plot_joint_datasets(
                    &refs,
                    arm.robot().lower(),
                    arm.robot().upper(),
                    a.n,
                    &a.out,
                ),
            }
            .with_context(|| format!("plotting {} datasets", sets.len()))?;
            println!("{}", a.out.display());
            Ok(())
        }
    }
}
