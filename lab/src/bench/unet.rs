//! The diffusion planner's network in Rust (tch) against the PyTorch reference: one
//! training step and one DDIM run on the same U-Net, batch and optimiser, 2 threads
//! each, run back to back.

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use tch::{nn, Device, Kind, Tensor};

use ambient_nmp::diffusion::{Diffusion, Prediction, Sampler};
use ambient_nmp::schedule::NoiseSchedule;
use ambient_nmp::train::{AdamW, OptimConfig};
use ambient_nmp::unet::{ConditionalUnet1D, UnetConfig};

use super::stats::median_time;
use crate::LabError;

/// The PyTorch side: `python/ambient_ref/bench_unet.py` in this source tree (it imports
/// the reference U-Net beside it), run by the project's venv.
pub fn reference_script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../python/ambient_ref/bench_unet.py")
}

/// What to time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct UnetBenchConfig {
    /// Waypoints per plan.
    pub horizon: i64,
    /// Plans per training step.
    pub batch: i64,
    /// Plans sampled per DDIM run.
    pub samples: i64,
    pub ddim_steps: usize,
    /// Timed repetitions (median reported); time grows linearly.
    pub repeats: usize,
}

impl Default for UnetBenchConfig {
    fn default() -> Self {
        Self {
            horizon: 64,
            batch: 256,
            samples: 100,
            ddim_steps: 10,
            repeats: 10,
        }
    }
}

/// Median seconds of each measure on both sides.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct UnetReport {
    pub model: UnetConfig,
    pub parameters: i64,
    pub config: UnetBenchConfig,
    pub rust_train_step_s: f64,
    pub pytorch_train_step_s: f64,
    pub rust_ddim_s: f64,
    pub pytorch_ddim_s: f64,
}

impl UnetReport {
    /// The comparison table, headed by the model and plan shape.
    pub fn markdown(&self) -> String {
        let c = &self.config;
        format!(
            "model {:?}, {} parameters, plans [{}, {}, {}], 2 threads, median of {}\n\
             | measure | Rust (tch) | PyTorch | Rust / PyTorch |\n|---|---|---|---|\n\
             | training step, batch {} | {:.3} s | {:.3} s | {:.2}x |\n\
             | DDIM, {} plans x {} steps | {:.3} s | {:.3} s | {:.2}x |\n",
            self.model.down_dims,
            self.parameters,
            c.batch,
            self.model.dof,
            c.horizon,
            c.repeats,
            c.batch,
            self.rust_train_step_s,
            self.pytorch_train_step_s,
            self.rust_train_step_s / self.pytorch_train_step_s,
            c.samples,
            c.ddim_steps,
            self.rust_ddim_s,
            self.pytorch_ddim_s,
            self.rust_ddim_s / self.pytorch_ddim_s
        )
    }
}

/// Times `model` in Rust, then runs `python` on [`reference_script`] for the same in
/// PyTorch.
pub fn run(
    model: &UnetConfig,
    config: &UnetBenchConfig,
    python: &Path,
) -> Result<UnetReport, LabError> {
    let c = config;
    tch::set_num_threads(2);
    tch::manual_seed(0);
    let vs = nn::VarStore::new(Device::Cpu);
    let dof = model.dof;
    let net = ConditionalUnet1D::new(&vs.root(), model, 2 * dof);
    let params = vs.trainable_variables();
    let parameters: i64 = params.iter().map(|p| p.numel() as i64).sum();
    let mut opt = AdamW::new(&params);
    let oc = OptimConfig::default();
    let x = Tensor::randn([c.batch, dof, c.horizon], (Kind::Float, Device::Cpu));
    let t = Tensor::randint(100, [c.batch], (Kind::Int64, Device::Cpu));
    let cond = Tensor::randn([c.batch, 2 * dof], (Kind::Float, Device::Cpu));
    let target = Tensor::randn([c.batch, dof, c.horizon], (Kind::Float, Device::Cpu));
    let rust_train_step_s = median_time(c.repeats, || {
        for p in &params {
            let mut g = p.grad();
            if g.defined() {
                let _ = g.zero_();
            }
        }
        let loss = net
            .forward(&x, &t, &cond)
            .mse_loss(&target, tch::Reduction::Mean);
        loss.backward();
        opt.step(&params, 1e-4, &oc);
    });
    let diffusion = Diffusion {
        schedule: NoiseSchedule::squaredcos_cap_v2(100),
        prediction: Prediction::Epsilon,
        clip_sample: true,
    };
    let cs = Tensor::randn([c.samples, 2 * dof], (Kind::Float, Device::Cpu));
    let denoiser = |xt: &Tensor, tt: &Tensor| net.forward(xt, tt, &cs);
    let rust_ddim_s = median_time(c.repeats, || {
        let x_t = Tensor::randn([c.samples, dof, c.horizon], (Kind::Float, Device::Cpu));
        let _ = diffusion.sample(&denoiser, x_t, Sampler::ddim(c.ddim_steps));
    });

    let (pytorch_train_step_s, pytorch_ddim_s) = pytorch(model, config, python)?;
    Ok(UnetReport {
        model: model.clone(),
        parameters,
        config: config.clone(),
        rust_train_step_s,
        pytorch_train_step_s,
        rust_ddim_s,
        pytorch_ddim_s,
    })
}

/// The PyTorch reference's (training step, DDIM run) median seconds.
fn pytorch(model: &UnetConfig, c: &UnetBenchConfig, python: &Path) -> Result<(f64, f64), LabError> {
    let dir = std::env::temp_dir().join(format!("ambient-bench-{}", std::process::id()));
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| LabError::Io { path, source }
    };
    std::fs::create_dir_all(&dir).map_err(io(&dir))?;
    let cfg_path = dir.join("unet.json");
    std::fs::write(&cfg_path, serde_json::to_string(model)?).map_err(io(&cfg_path))?;
    let out = std::process::Command::new(python)
        .arg(reference_script())
        .arg(&cfg_path)
        .args([c.horizon, c.batch, c.samples].map(|v| v.to_string()))
        .args([c.ddim_steps, c.repeats].map(|v| v.to_string()))
        .output()
        .map_err(io(python));
    std::fs::remove_dir_all(&dir).ok();
    let out = out?;
    if !out.status.success() {
        return Err(LabError::Reference {
            what: "the PyTorch reference benchmark".into(),
            message: String::from_utf8_lossy(&out.stderr).into_owned(),
        });
    }
    let py: serde_json::Value = serde_json::from_slice(&out.stdout)?;
    let field = |k: &str| py[k].as_f64().unwrap_or(f64::NAN);
    Ok((field("train_step_s"), field("ddim_s")))
}
