//! An arm planner on every valid MotionBenchMaker problem (or on procedural scenes with
//! their query files), against VAMP's recorded times where they exist
//! (`ambient bench mbm`). The planning itself is `ambient_planners::mbm_bench`; this
//! adds the comparison with VAMP, the machine, and the printed tables.

use serde::Serialize;
use std::path::Path;

use ambient_planners::mbm_bench::{
    compare_with_vamp, run_mbm, MbmBenchConfig, MbmReport, VampComparison,
};
use ambient_scenes::arm::mbm::MbmInstance;

use crate::machine::Cpu;
use crate::LabError;

/// The benchmark's JSON (docs/FORMATS.md, "MotionBenchMaker benchmark"): the planner's
/// report, VAMP's times beside it when a truth file was given, and the CPU.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MbmRun {
    #[serde(flatten)]
    pub report: MbmReport,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub vamp: Option<VampComparison>,
    pub cpu: Cpu,
}

/// Plans every valid problem of `problems` with `config`; compares with the VAMP truth
/// file `truth` (plain or gzipped JSON) when given. `progress(done, total)` after each
/// problem.
pub fn run(
    problems: &[MbmInstance],
    config: &MbmBenchConfig,
    truth: Option<&Path>,
    progress: impl FnMut(usize, usize),
) -> Result<MbmRun, LabError> {
    let report = run_mbm(problems, config, progress)?;
    let vamp = match truth {
        None => None,
        Some(path) => {
            let text = ambient_scenes::io::read_text(path)?;
            Some(compare_with_vamp(&report, &text, path).map_err(|message| {
                LabError::Reference {
                    what: "VAMP's times".into(),
                    message,
                }
            })?)
        }
    };
    Ok(MbmRun {
        report,
        vamp,
        cpu: Cpu::detect(),
    })
}

impl MbmRun {
    /// The tables the command prints; `source` names the problems (a file, or "N scenes").
    pub fn markdown(&self, source: &str, cylinders: &str) -> String {
        let report = &self.report;
        let s = &report.summary;
        let simplified = report.config.plan.simplify.is_some();
        let mut out = format!(
            "{} on {} ({} cylinders{}): {} / {} solved\n",
            report.planner,
            source,
            cylinders,
            if simplified { ", simplified" } else { "" },
            s.solved,
            s.problems
        );
        out += "| time (µs) | median | mean | p95 |\n|---|---:|---:|---:|\n";
        for (name, t) in [
            ("plan", s.plan_us),
            ("solve (OMPL's own)", s.solve_us),
            ("scene set-up", s.setup_us),
            ("simplify", s.simplify_us),
            ("total", s.total_us),
        ] {
            out += &format!(
                "| {name} | {:.1} | {:.1} | {:.1} |\n",
                t.median, t.mean, t.p95
            );
        }
        match &self.vamp {
            None => {
                out += "| scenario | problems | solved | plan median (µs) | mean | p95 |\n|---|---:|---:|---:|---:|---:|\n";
                for (name, sc) in &report.scenarios {
                    out += &format!(
                        "| {name} | {} | {} | {:.1} | {:.1} | {:.1} |\n",
                        sc.problems, sc.solved, sc.plan_us.median, sc.plan_us.mean, sc.plan_us.p95
                    );
                }
            }
            Some(c) => {
                out += &format!(
                    "VAMP on the same {} problems: {} solved, median {:.1} µs, mean {:.1}, p95 {:.1}; \
                     ours / VAMP median: plan {:.2}×, plan + simplify {:.2}×\n",
                    c.problems,
                    c.vamp_solved,
                    c.vamp_plan_us.median,
                    c.vamp_plan_us.mean,
                    c.vamp_plan_us.p95,
                    c.plan_median_ratio,
                    c.total_median_ratio
                );
                out += "| scenario | problems | ours median (µs) | mean | p95 | VAMP median | mean | p95 | ours / VAMP (median) |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|\n";
                for (name, sc) in &c.scenarios {
                    out += &format!(
                        "| {name} | {} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.2}× |\n",
                        sc.problems,
                        sc.plan_us.median,
                        sc.plan_us.mean,
                        sc.plan_us.p95,
                        sc.vamp_plan_us.median,
                        sc.vamp_plan_us.mean,
                        sc.vamp_plan_us.p95,
                        sc.plan_median_ratio
                    );
                }
            }
        }
        out += &format!(
            "CPU: {} ({}); VAMP's times were recorded on another machine, so compare ratios \
             taken in one run\n",
            self.cpu.model, self.cpu.simd
        );
        out
    }
}
