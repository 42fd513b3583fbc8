//! The t_min classifier's annotation of a D_q dataset, as files in one folder: every
//! sample's σ_tmin for training (`sigma.safetensors`), the classifier's curve
//! (`curve.csv`, `curve.svg`) and a summary with the dataset's σ_tmin
//! (`annotation.json`). `ambient annotate` and the sweep's `ambient-annotated` run both
//! make it here.

use plotters::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

use ambient_datasets::atomic::write_atomic;
use ambient_datasets::Dataset;
use ambient_nmp::classifier::{annotate, Annotation, ClassifierConfig};
use ambient_nmp::diffusion::{Diffusion, Prediction};
use ambient_nmp::schedule::NoiseSchedule;
use ambient_nmp::train::{Normalizer, PlanTensors};

use super::error::{Context, HarnessError, Result};

/// The per-sample σ file, which training reads (`DqEntry::annotations`).
pub const SIGMA_FILE: &str = "sigma.safetensors";
/// The summary, [`AnnotationSummary`] as JSON.
pub const SUMMARY_FILE: &str = "annotation.json";

/// What an annotation folder's `annotation.json` records: its inputs and settings, and
/// the classifier's result for the whole dataset.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AnnotationSummary {
    pub dp: PathBuf,
    pub dq: PathBuf,
    pub seed: u64,
    pub classifier_steps: usize,
    /// The threshold margin: t_min is where E_q[c] reaches `0.5 − tau`.
    pub tau: f64,
    pub threshold: f64,
    /// The dataset's t_min, a diffusion step of the `diffusion_steps`-step schedule.
    pub t_min: usize,
    /// σ at `t_min`.
    pub sigma_tmin: f64,
    /// The classifier's binary cross-entropy at its last training step.
    pub final_bce: f64,
    /// Steps of the squared-cosine noise schedule the classifier saw (the training
    /// schedule's, so that its σ map to the same steps).
    #[serde(default = "hundred")]
    pub diffusion_steps: usize,
    /// Every classifier setting (absent in older files, which [`Self::made_with`] then
    /// judges by `seed`, `classifier_steps` and `tau` alone).
    #[serde(default)]
    pub classifier: Option<ClassifierConfig>,
}

fn hundred() -> usize {
    100
}

impl AnnotationSummary {
    /// Whether this annotation was made from `dp` and `dq` with `cfg` on a
    /// `diffusion_steps`-step schedule.
    pub fn made_with(
        &self,
        dp: &Path,
        dq: &Path,
        cfg: &ClassifierConfig,
        diffusion_steps: usize,
    ) -> bool {
        let settings = match &self.classifier {
            Some(made) => made == cfg,
            None => {
                self.seed == cfg.seed && self.classifier_steps == cfg.steps && self.tau == cfg.tau
            }
        };
        self.dp == dp && self.dq == dq && self.diffusion_steps == diffusion_steps && settings
    }
}

/// Trains the t_min classifier on `dp` against `dq` (noised on the squared-cosine
/// schedule of `diffusion_steps` steps, the training schedule's) and writes the
/// annotation of every `dq` sample into `out`, the per-sample σ file last, so that a
/// folder holding it is a finished annotation. `progress(step, bce)` follows the
/// classifier's training.
///
/// ```no_run
/// use ambient_eval::harness::annotate_dq;
/// use ambient_nmp::classifier::ClassifierConfig;
/// let cfg = ClassifierConfig { steps: 200, ..ClassifierConfig::default() };
/// let s = annotate_dq("data/maze/dp".as_ref(), "data/maze/dq".as_ref(), "ann".as_ref(),
///     &cfg, 100, tch::Device::Cpu, &|_, _| {}).unwrap();
/// println!("sigma_tmin = {} (t_min = {})", s.sigma_tmin, s.t_min);
/// ```
pub fn annotate_dq(
    dp: &Path,
    dq: &Path,
    out: &Path,
    cfg: &ClassifierConfig,
    diffusion_steps: usize,
    dev: tch::Device,
    progress: &dyn Fn(usize, f64),
) -> Result<AnnotationSummary> {
    cfg.check()
        .map_err(|e| HarnessError::Invalid(format!("classifier: {e}")))?;
    let (p, q) = (Dataset::open(dp)?, Dataset::open(dq)?);
    p.check_compatible(&q)?;
    let b = p.bounds().union(&q.bounds());
    let norm = Normalizer {
        lower: b.lower,
        upper: b.upper,
    };
    let tensors =
        |d: &Dataset| PlanTensors::new(d.plans(), d.len(), d.horizon(), d.dof(), &norm, dev).plans;
    let diffusion = Diffusion {
        schedule: NoiseSchedule::squaredcos_cap_v2(diffusion_steps),
        prediction: Prediction::Epsilon,
        clip_sample: false,
    };
    let ann = annotate(&tensors(&p), &tensors(&q), &diffusion, cfg, progress);
    let summary = AnnotationSummary {
        dp: dp.to_path_buf(),
        dq: dq.to_path_buf(),
        seed: cfg.seed,
        classifier_steps: cfg.steps,
        tau: ann.tau,
        threshold: ann.threshold,
        t_min: ann.t_min,
        sigma_tmin: ann.sigma_tmin,
        final_bce: ann.final_loss,
        diffusion_steps,
        classifier: Some(cfg.clone()),
    };
    std::fs::create_dir_all(out).with_context(|| format!("{}: cannot create", out.display()))?;
    write_outputs(out, &ann, &summary, &diffusion.schedule)?;
    Ok(summary)
}

/// The summary of the finished annotation in `dir`, or `None` when there is none (no
/// per-sample σ file: never made, or stopped before its end).
pub fn read_annotation(dir: &Path) -> Result<Option<AnnotationSummary>> {
    if !dir.join(SIGMA_FILE).exists() {
        return Ok(None);
    }
    let path = dir.join(SUMMARY_FILE);
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("{}: cannot read", path.display()))?;
    serde_json::from_str(&text).map(Some).map_err(|e| {
        HarnessError::Invalid(format!(
            "{}: not an annotation summary: {e}",
            path.display()
        ))
    })
}

fn write_outputs(
    out: &Path,
    ann: &Annotation,
    summary: &AnnotationSummary,
    schedule: &NoiseSchedule,
) -> Result<()> {
    let write = |name: &str, bytes: &[u8]| -> Result<()> {
        let path = out.join(name);
        write_atomic(&path, bytes).with_context(|| format!("{}: cannot write", path.display()))
    };
    write(
        SUMMARY_FILE,
        (serde_json::to_string_pretty(summary)? + "\n").as_bytes(),
    )?;
    let mut csv = String::from("t,sigma,mean_c_q,mean_c_p\n");
    for t in 0..ann.mean_q.len() {
        csv += &format!(
            "{t},{},{},{}\n",
            schedule.sigma(t),
            ann.mean_q[t],
            ann.mean_p[t]
        );
    }
    write("curve.csv", csv.as_bytes())?;
    let mut svg = String::new();
    plot_curve(&mut svg, ann)
        .map_err(|e| HarnessError::Invalid(format!("drawing curve.svg: {e}")))?;
    write("curve.svg", svg.as_bytes())?;
    // The per-sample annotations, which training reads, come last: a folder holding them
    // is a finished annotation.
    let n = ann.sample_sigma_tmin.len() as i64;
    let tmin = tch::Tensor::from_slice(&ann.sample_sigma_tmin).to_kind(tch::Kind::Float);
    let tmax = tch::Tensor::zeros([n], (tch::Kind::Float, tch::Device::Cpu));
    let sigma = out.join(SIGMA_FILE);
    ambient_nmp::tensor_file::write_atomic(&[("sigma_tmin", tmin), ("sigma_tmax", tmax)], &sigma)
        .map_err(|e| HarnessError::Invalid(format!("{}: cannot write: {e}", sigma.display())))
}

fn plot_curve(
    svg: &mut String,
    ann: &Annotation,
) -> std::result::Result<(), Box<dyn std::error::Error>> {
    ambient_datasets::plot::register_fonts();
    let root = SVGBackend::with_string(svg, (640, 420)).into_drawing_area();
    root.fill(&WHITE)?;
    let steps = ann.mean_q.len() as f64;
    let mut chart = ChartBuilder::on(&root)
        .caption("classifier output on noisy plans", ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(32)
        .y_label_area_size(40)
        .build_cartesian_2d(0.0..steps, 0.0..1.0)?;
    chart
        .configure_mesh()
        .x_desc("diffusion step t")
        .y_desc("mean c(A_t, t)")
        .draw()?;
    let line = |v: &[f64]| {
        v.iter()
            .enumerate()
            .map(|(t, &c)| (t as f64, c))
            .collect::<Vec<_>>()
    };
    chart
        .draw_series(LineSeries::new(line(&ann.mean_q), BLUE.stroke_width(2)))?
        .label("D_q")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 16, y)], BLUE));
    chart
        .draw_series(LineSeries::new(line(&ann.mean_p), RED.stroke_width(2)))?
        .label("D_p")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 16, y)], RED));
    chart.draw_series(DashedLineSeries::new(
        [(0.0, ann.threshold), (steps, ann.threshold)],
        6,
        4,
        BLACK.stroke_width(1),
    ))?;
    chart.draw_series([Circle::new(
        (ann.t_min as f64, ann.threshold),
        5,
        BLACK.filled(),
    )])?;
    chart.configure_series_labels().border_style(BLACK).draw()?;
    root.present()?;
    Ok(())
}
