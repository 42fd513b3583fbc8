//! The machine a benchmark ran on, recorded beside every timing.

use serde::Serialize;

/// The processor a benchmark ran on: its model name (from `/proc/cpuinfo`) and the
/// widest SIMD level it has (`avx512`, `avx2` or `baseline`), for the JSON beside each
/// figure — timings from different CPU kinds are not comparable, ratios within one run
/// are.
///
/// ```
/// let cpu = ambient_lab::machine::Cpu::detect();
/// assert!(["avx512", "avx2", "baseline"].contains(&cpu.simd));
/// ```
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Cpu {
    pub model: String,
    pub simd: &'static str,
}

impl Cpu {
    /// This machine's processor.
    pub fn detect() -> Self {
        let model = std::fs::read_to_string("/proc/cpuinfo")
            .ok()
            .and_then(|text| {
                text.lines()
                    .find(|l| l.starts_with("model name"))
                    .and_then(|l| l.split_once(':'))
                    .map(|(_, v)| v.trim().to_string())
            })
            .unwrap_or_else(|| "unknown".into());
        #[cfg(target_arch = "x86_64")]
        let simd = if std::is_x86_feature_detected!("avx512f") {
            "avx512"
        } else if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
            "avx2"
        } else {
            "baseline"
        };
        #[cfg(not(target_arch = "x86_64"))]
        let simd = "baseline";
        Self { model, simd }
    }
}
