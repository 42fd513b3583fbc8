//! `ambient view`: a scene and its plans in meshcat, live on 127.0.0.1 or as one HTML file.

use anyhow::Result;
use clap::Args;
use std::path::PathBuf;

use ambient_viewer::assets::ViewerFiles;
use ambient_viewer::plans::{resolve, PlanSource, ViewRequest};
use ambient_viewer::server::Server;
use ambient_viewer::view::build_view;
use ambient_viewer::Style;

#[derive(Args)]
pub struct ViewArgs {
    /// Scene file (maze or arm); optional where the plans' eval.json names a built-in scene.
    #[arg(long)]
    scene: Option<PathBuf>,
    /// `plans.safetensors` files (as `ambient eval` writes), repeatable: several
    /// planners' plans for the same query, each under its own path.
    #[arg(long, conflicts_with_all = ["eval", "dataset"])]
    plans: Vec<PathBuf>,
    /// An evaluation folder (`ambient eval --out`).
    #[arg(long, conflicts_with = "dataset")]
    eval: Option<PathBuf>,
    /// A dataset folder; shows sample `--index`.
    #[arg(long, requires = "index")]
    dataset: Option<PathBuf>,
    /// The dataset sample to show.
    #[arg(long, requires = "dataset")]
    index: Option<usize>,
    /// The query of the plans files to show.
    #[arg(long, default_value_t = 0)]
    query: usize,
    /// Show every best-of-N candidate of the query, the selected one highlighted.
    #[arg(long)]
    candidates: bool,
    /// Show the arm's collision spheres at first (they are always in the controls).
    #[arg(long)]
    spheres: bool,
    /// Write one self-contained HTML file instead of serving.
    #[arg(long)]
    html: Option<PathBuf>,
    /// Serve on 127.0.0.1:PORT (default: the first free port from 7000 upward).
    #[arg(long)]
    port: Option<u16>,
}

pub fn run(a: ViewArgs) -> Result<()> {
    let source = match (&a.eval, &a.dataset, a.plans.is_empty()) {
        (Some(dir), _, _) => PlanSource::Eval(dir.clone()),
        (None, Some(dir), _) => PlanSource::Dataset {
            dir: dir.clone(),
            index: a.index.unwrap_or(0),
        },
        (None, None, false) => PlanSource::Plans(a.plans.clone()),
        (None, None, true) => PlanSource::None,
    };
    let request = ViewRequest {
        scene: a.scene.clone(),
        source,
        query: a.query,
        candidates: a.candidates,
    };
    let (scene, query) = resolve(&request)?;
    let style = Style {
        show_robot_spheres: a.spheres,
        ..Style::default()
    };
    let commands = build_view(&scene, query.as_ref(), &style)?;
    let files = ViewerFiles::from_venv()?;
    let plans = query.as_ref().map_or(0, |q| q.plans.len());
    if let Some(out) = &a.html {
        super::ensure_parent(out)?;
        let title = format!("ambient view: {}", scene.name());
        ambient_viewer::html::write_html(&commands, &files, &title, out)?;
        println!(
            "{}: scene {} with {plans} plan(s), {} commands",
            out.display(),
            scene.name(),
            commands.len()
        );
        return Ok(());
    }
    let server = Server::bind(a.port, &commands, files)?;
    println!(
        "meshcat: {} (scene {} with {plans} plan(s)); Ctrl-C stops",
        server.url(),
        scene.name()
    );
    server.serve()?;
    Ok(())
}
