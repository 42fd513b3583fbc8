//! `ambient psd`: the average power spectral density of datasets' plans and its
//! power-law slope.

use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;

use ambient_datasets::atomic::write_atomic;
use ambient_datasets::psd::{plot_psd, Psd};

#[derive(Args)]
pub struct PsdArgs {
    /// Dataset folders (one spectrum each).
    #[arg(required = true)]
    datasets: Vec<PathBuf>,
    /// SVG plot; the figures go to the same name with `.json`.
    #[arg(long, default_value = "psd.svg")]
    out: PathBuf,
}

/// The PSD of one dataset, normalised over its own plans.
pub fn dataset_psd(dir: &std::path::Path) -> Result<Psd> {
    Ok(ambient_eval::harness::dataset_psd(dir)?)
}

pub fn run(a: PsdArgs) -> Result<()> {
    let mut spectra = Vec::new();
    for dir in &a.datasets {
        let psd = dataset_psd(dir)?;
        println!(
            "{}: PSD slope {:.2} over {} plans",
            dir.display(),
            psd.slope,
            psd.plans
        );
        spectra.push((dir.display().to_string(), psd));
    }
    super::ensure_parent(&a.out)?;
    let refs: Vec<(String, &Psd)> = spectra.iter().map(|(n, p)| (n.clone(), p)).collect();
    plot_psd(&refs, &a.out)?;
    let json = a.out.with_extension("json");
    let body: serde_json::Value = spectra
        .iter()
        .map(|(n, p)| (n.clone(), serde_json::to_value(p).expect("plain data")))
        .collect::<serde_json::Map<_, _>>()
        .into();
    write_atomic(&json, serde_json::to_string_pretty(&body)?.as_bytes())
        .with_context(|| format!("{}: cannot write", json.display()))?;
    println!("plot {}, figures {}", a.out.display(), json.display());
    Ok(())
}
