//! The sweep's reports: `results.json`, the paper-style table in `results.md`, and the
//! smoothness-vs-success Pareto plot.

use ambient_datasets::atomic::write_atomic;
use ambient_nmp::policy::Policy;

use super::error::{Context, Result};
use super::grid::{Method, RunResult, SweepResults};
use super::sweep_config::SweepConfig;
use crate::environment::Environment;
use crate::{plot_pareto, MeanSe, Metrics, ParetoPoint, ParetoSeries};

fn capitalised(s: &str) -> String {
    let mut c = s.chars();
    c.next().map_or(String::new(), |f| {
        f.to_uppercase().collect::<String>() + c.as_str()
    })
}

fn pct(m: &Metrics) -> String {
    format!(
        "{:.1} % [{:.1}, {:.1}]",
        100.0 * m.success_rate,
        100.0 * m.success_ci.lower,
        100.0 * m.success_ci.upper
    )
}

/// Mean ± SE with at least three significant digits for the mean (closed-loop figures
/// are tens of m²/s⁴, open-loop ones tens of thousands).
fn smooth(m: &Option<MeanSe>) -> String {
    m.map_or("n/a".into(), |s| {
        let digits = if s.mean.abs() < 100.0 { 1 } else { 0 };
        format!("{:.*} ± {:.*}", digits, s.mean, digits, s.standard_error)
    })
}

fn param(r: &RunResult) -> String {
    match (r.parameter, r.method) {
        // The classifier's σ_tmin is a measurement, not a grid value.
        (Some(v), Method::AmbientAnnotated) => {
            format!("per sample ({} = {v:.3})", r.method.parameter())
        }
        (Some(v), _) => format!("{} = {v}", r.method.parameter()),
        (None, _) => "—".into(),
    }
}

/// Writes `results.json`, `results.md` and the Pareto plot of a finished sweep on `env`.
pub(crate) fn write_reports(
    cfg: &SweepConfig,
    env: &dyn Environment,
    res: &SweepResults,
    command: &str,
) -> Result<()> {
    let file = |stem: &str, ext: &str| cfg.eval.report(&cfg.out, stem, ext);
    let path = file("results", "json");
    write_atomic(&path, serde_json::to_string_pretty(res)?.as_bytes())
        .with_context(|| format!("{}: cannot write", path.display()))?;

    let mut series = Vec::new();
    // Ambient blue and co-training red, as in the paper's figure (series take the
    // palette's colours in order).
    for method in [
        Method::Ambient,
        Method::Cotrain,
        Method::Filter,
        Method::Ablation,
        Method::AmbientAnnotated,
    ] {
        let points: Vec<ParetoPoint> = res
            .runs
            .iter()
            .filter(|r| r.method == method)
            .filter_map(|r| {
                let s = r.metrics.smoothness?;
                Some(ParetoPoint {
                    label: match (r.parameter, method) {
                        (Some(v), Method::AmbientAnnotated) => format!("{v:.3}"),
                        (Some(v), _) => format!("{v}"),
                        (None, _) => String::new(),
                    },
                    success: r.metrics.success_rate,
                    success_ci: r.metrics.success_ci,
                    smoothness: s.mean,
                    smoothness_se: s.standard_error,
                })
            })
            .collect();
        if !points.is_empty() {
            series.push(ParetoSeries {
                name: method.title().into(),
                points,
            });
        }
    }
    let references: Vec<(String, f64)> = res
        .datasets
        .iter()
        .filter_map(|d| Some((d.name.clone(), d.metrics.smoothness?.mean)))
        .collect();
    plot_pareto(
        &series,
        &references,
        &match cfg.train.policy {
            Policy::Chunk(_) => format!(
                "smoothness vs success ({}, closed-loop rollouts, real time)",
                env.kind()
            ),
            Policy::FullPlan => format!(
                "smoothness vs success ({}, open-loop plans, T = 1 s)",
                env.kind()
            ),
        },
        &file("pareto", "svg"),
        &file("pareto", "png"),
    )?;

    let mut md = String::new();
    let heading = match env.kind() {
        "maze" => "Maze".to_string(),
        kind => format!("{} ({})", capitalised(kind), env.name()),
    };
    md.push_str(&format!("# {heading} sweep: smoothness vs success\n\n"));
    let criteria = cfg.eval.criteria.unwrap_or_else(|| env.default_criteria());
    let (planner, timing) = match cfg.train.policy {
        Policy::Chunk(c) => (
            format!(
                "closed-loop rollouts (chunks of {} positions at {} s{}, {} executed{}, time \
                 limit {} s)",
                c.action_steps,
                c.dt,
                match c.include_observed {
                    true => format!(" starting with the {} observed (inpainted)", c.obs_steps),
                    false => String::new(),
                },
                c.execute_steps,
                match cfg
                    .eval
                    .low_pass_time_constant
                    .unwrap_or(c.low_pass_time_constant)
                {
                    tau if tau > 0.0 => {
                        format!(" through a first-order low-pass filter of time constant {tau} s")
                    }
                    _ => String::new(),
                },
                c.time_limit
            ),
            "through the positions at their real times, over each trajectory's duration \
             (m²/s⁴; the datasets' plans resampled at the same period)",
        ),
        Policy::FullPlan => (
            "open-loop full plans".to_string(),
            "at normalised duration T = 1 s",
        ),
    };
    md.push_str(&format!(
        "Produced by `{command}` in {:.0} s (this invocation; finished runs are read back). \
         {} held-out queries, {planner}, sampled with {}, best of {}, success = {}; smoothness = mean \
         squared acceleration of the not-a-knot cubic spline {timing}, over successful plans. \
         Intervals: 95 % Clopper–Pearson; ± is one standard error.\n\n",
        res.wall_time_s,
        cfg.eval.queries,
        cfg.eval
            .diffusion_sampler
            .unwrap_or(cfg.train.sampler)
            .label(cfg.train.diffusion_steps),
        cfg.eval.best_of,
        env.success_rule(&criteria)
    ));
    md.push_str("| Training algo. | best hyper-parameter | success rate | smoothness ↓ |\n");
    md.push_str("|---|---|---|---|\n");
    for (method, name) in &res.best {
        if let Some(r) = res.runs.iter().find(|r| &r.name == name) {
            md.push_str(&format!(
                "| {} | {} | {} | {} |\n",
                method.title(),
                param(r),
                pct(&r.metrics),
                smooth(&r.metrics.smoothness)
            ));
        }
    }
    md.push_str(
        "\nBest hyper-parameter: the highest success rate; among runs within one \
         percentage point of it, the smoothest.\n",
    );
    if let Some(sel) = cfg.eval.select_snapshot {
        md.push_str(&format!(
            "\nEach run is evaluated at its snapshot (one every {} steps) that did best, by \
             the same rule, on {} separate validation queries (seed {}); every snapshot's \
             validation figures: `runs/NAME/{}.csv`.\n",
            cfg.snapshot_every,
            sel.queries,
            sel.seed,
            cfg.eval.named("snapshots")
        ));
    }
    md.push_str("\n## Every run\n\n");
    md.push_str("| run | method | parameter | success rate | smoothness (successful) | smoothness (all) | collision-free | train s | evaluated step |\n");
    md.push_str("|---|---|---|---|---|---|---|---|---|\n");
    for r in &res.runs {
        md.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {:.1} % | {} | {} |\n",
            r.name,
            r.method.title(),
            param(r),
            pct(&r.metrics),
            smooth(&r.metrics.smoothness),
            smooth(&r.metrics.smoothness_all),
            100.0 * r.metrics.collision_free_rate,
            match (r.train_wall_time_s, r.trained_together) {
                (None, _) => "—".into(),
                (Some(s), None) => format!("{s:.0}"),
                (Some(s), Some(k)) => format!("{s:.0} (its share; {k} trained together)"),
            },
            r.snapshot_step
                .map_or("last".into(), |s| format!("{s} (selected)"))
        ));
    }
    if res.runs.iter().any(|r| !r.snapshots.is_empty()) {
        md.push_str(
            "\n## Snapshots on the validation queries\n\n| run | step | success rate | \
             smoothness (successful) |\n|---|---|---|---|\n",
        );
        for r in &res.runs {
            for sc in &r.snapshots {
                let mark = if Some(sc.step) == r.snapshot_step {
                    " (selected)"
                } else {
                    ""
                };
                md.push_str(&format!(
                    "| {} | {}{mark} | {} | {} |\n",
                    r.name,
                    sc.step,
                    pct(&sc.metrics),
                    smooth(&sc.metrics.smoothness)
                ));
            }
        }
    }
    md.push_str("\n## The datasets themselves\n\n| dataset | plans | success rate | smoothness | PSD slope |\n|---|---|---|---|---|\n");
    for d in &res.datasets {
        md.push_str(&format!(
            "| {} | {} | {} | {} | {:.2} |\n",
            d.name,
            d.metrics.count,
            pct(&d.metrics),
            smooth(&d.metrics.smoothness),
            d.psd_slope
        ));
    }
    md.push_str(&format!(
        "\n![smoothness vs success]({})\n",
        cfg.eval.named("pareto") + ".png"
    ));
    let path = file("results", "md");
    write_atomic(&path, md.as_bytes()).with_context(|| format!("{}: cannot write", path.display()))
}
