//! A run's checkpoint: the weights, their EMA, the optimiser state and the JSON that
//! says what they are ([`CheckpointMeta`]), written as one unit and read back to resume
//! training or to plan.

use serde::{Deserialize, Serialize};
use std::path::Path;
use tch::{nn, Device, Tensor};

use super::{build_net, check_config, TrainConfig, TrainError, TrainSource, Trainer, MAX_HORIZON};
use crate::diffusion::Diffusion;
use crate::distill_config::Distillation;
use crate::schedule::NoiseSchedule;
use crate::train::{AdamW, Normalizer};

/// What a checkpoint records beside the weights.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CheckpointMeta {
    pub config: TrainConfig,
    pub normalizer: Normalizer,
    /// The network's horizon: waypoints per plan, or actions per chunk.
    pub horizon: usize,
    pub dof: usize,
    /// Optimiser steps taken.
    pub step: usize,
    /// Wall-clock seconds spent in those steps over every session that trained the run
    /// (its share when it trained together with others; [`Trainer::train_time_s`]).
    /// Absent in checkpoints written before it was recorded, and then unknown for the
    /// run from there on.
    #[serde(default)]
    pub train_time_s: Option<f64>,
    /// Free-form provenance (dataset manifests, hashes) from the caller.
    pub provenance: serde_json::Value,
    /// For a distilled student: its teacher and the distillation's settings
    /// ([`crate::distill`]); absent for a planner trained on data.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub distillation: Option<Distillation>,
}

impl Trainer {
    /// Writes the checkpoint into `dir` (weights, EMA weights, optimiser state, JSON
    /// metadata) as one unit: everything goes into `dir.tmp`, which then replaces `dir`
    /// (the previous checkpoint is kept as `dir.old` until the swap is done), so a kill
    /// at any point leaves a complete checkpoint behind.
    pub fn save(&self, dir: &Path, provenance: serde_json::Value) -> Result<(), TrainError> {
        let tmp = dir.with_extension("tmp");
        let old = dir.with_extension("old");
        if tmp.exists() {
            std::fs::remove_dir_all(&tmp).map_err(|e| ck(&tmp, e))?;
        }
        std::fs::create_dir_all(&tmp).map_err(|e| ck(&tmp, e))?;
        let vars = |vs: &nn::VarStore| -> Vec<(String, Tensor)> {
            let mut v: Vec<_> = vs.variables().into_iter().collect();
            v.sort_by(|a, b| a.0.cmp(&b.0));
            v
        };
        Tensor::write_safetensors(&vars(&self.vs), tmp.join("model.safetensors"))?;
        Tensor::write_safetensors(&vars(&self.ema_vs), tmp.join("ema.safetensors"))?;
        Tensor::write_safetensors(&self.opt.named(), tmp.join("optimizer.safetensors"))?;
        let meta = CheckpointMeta {
            config: self.config.clone(),
            normalizer: self.normalizer.clone(),
            horizon: self.horizon,
            dof: self.dof,
            step: self.step,
            train_time_s: self.train_time_s,
            provenance,
            distillation: self.distillation.clone(),
        };
        std::fs::write(
            tmp.join("checkpoint.json"),
            serde_json::to_string_pretty(&meta).expect("serialisable"),
        )
        .map_err(|e| ck(&tmp, e))?;
        if dir.exists() {
            if old.exists() {
                std::fs::remove_dir_all(&old).map_err(|e| ck(&old, e))?;
            }
            std::fs::rename(dir, &old).map_err(|e| ck(dir, e))?;
        }
        std::fs::rename(&tmp, dir).map_err(|e| ck(dir, e))?;
        if old.exists() {
            std::fs::remove_dir_all(&old).map_err(|e| ck(&old, e))?;
        }
        Ok(())
    }

    /// The complete checkpoint at `dir`, or the previous one a kill mid-swap left at
    /// `dir.old`.
    pub fn locate(dir: &Path) -> std::path::PathBuf {
        let old = dir.with_extension("old");
        if !dir.join("checkpoint.json").exists() && old.join("checkpoint.json").exists() {
            old
        } else {
            dir.to_path_buf()
        }
    }

    /// Reads a checkpoint's metadata.
    pub fn read_meta(dir: &Path) -> Result<CheckpointMeta, TrainError> {
        let path = Self::locate(dir).join("checkpoint.json");
        let text = std::fs::read_to_string(&path).map_err(|e| ck(&path, e))?;
        // The readers' one JSON path: names the field at fault
        // (`config.model.down_dims[1]`), on one line.
        ambient_scenes::io::parse_json(&text).map_err(|m| TrainError::Checkpoint {
            path,
            message: format!("not a valid checkpoint: {m}"),
        })
    }

    /// Continues the run saved in `dir` on the same `sources`.
    pub fn resume(
        dir: &Path,
        sources: Vec<TrainSource>,
        device: Device,
    ) -> Result<Self, TrainError> {
        let dir = &Self::locate(dir);
        let meta = Self::read_meta(dir)?;
        let mut t = Self::with_normalizer(
            meta.config.clone(),
            sources,
            meta.normalizer.clone(),
            device,
        )?;
        t.load_training_state(dir, &meta)?;
        Ok(t)
    }

    /// The training weights, their EMA, the optimiser's moments, the step count and the
    /// training time of the checkpoint in `dir` (whose metadata is `meta`): what a
    /// resumed run needs beyond its data.
    pub(crate) fn load_training_state(
        &mut self,
        dir: &Path,
        meta: &CheckpointMeta,
    ) -> Result<(), TrainError> {
        self.load_weights(dir)?;
        let path = dir.join("optimizer.safetensors");
        if !path.exists() {
            return Err(TrainError::Checkpoint {
                path,
                message: "missing: a checkpoint resumes only with its optimizer state".into(),
            });
        }
        let opt = Tensor::read_safetensors(&path)?;
        self.opt
            .load_named(&opt)
            .map_err(|message| TrainError::Checkpoint { path, message })?;
        self.step = meta.step;
        self.train_time_s = meta.train_time_s;
        self.distillation = meta.distillation.clone();
        Ok(())
    }

    /// A sampling-only planner from a checkpoint (EMA weights).
    pub fn load_for_sampling(dir: &Path, device: Device) -> Result<Self, TrainError> {
        let dir = &Self::locate(dir);
        let meta = Self::read_meta(dir)?;
        check_config(&meta.config).map_err(|e| TrainError::Checkpoint {
            path: dir.join("checkpoint.json"),
            message: e.to_string(),
        })?;
        let bad = |message: String| TrainError::Checkpoint {
            path: dir.join("checkpoint.json"),
            message,
        };
        if !(1..=MAX_HORIZON).contains(&meta.horizon) {
            return Err(bad(format!(
                "horizon = {}: must be 1 to {MAX_HORIZON}",
                meta.horizon
            )));
        }
        if meta.normalizer.lower.len() != meta.dof || meta.normalizer.upper.len() != meta.dof {
            return Err(bad(format!(
                "normalizer: {} lower and {} upper bounds for dof {}",
                meta.normalizer.lower.len(),
                meta.normalizer.upper.len(),
                meta.dof
            )));
        }
        let schedule = NoiseSchedule::squaredcos_cap_v2(meta.config.diffusion_steps);
        let vs = nn::VarStore::new(device);
        let net = build_net(&vs, &meta.config, meta.dof);
        let ema_vs = nn::VarStore::new(device);
        let ema_net = build_net(&ema_vs, &meta.config, meta.dof);
        let params = vs.trainable_variables();
        let mut t = Self {
            diffusion: Diffusion {
                schedule,
                prediction: meta.config.prediction,
                clip_sample: meta.config.clip_sample,
            },
            config: meta.config,
            normalizer: meta.normalizer,
            horizon: meta.horizon,
            dof: meta.dof,
            step: meta.step,
            train_time_s: meta.train_time_s,
            distillation: meta.distillation,
            device,
            opt: AdamW::new(&params),
            params,
            vs,
            ema_vs,
            net,
            ema_net,
            sampler: None,
            data: None,
        };
        t.load_ema_weights(dir)?;
        Ok(t)
    }

    /// The training weights and their EMA, as [`Trainer::resume`] needs them.
    fn load_weights(&mut self, dir: &Path) -> Result<(), TrainError> {
        Self::load_store(dir, "model.safetensors", &mut self.vs)?;
        self.load_ema_weights(dir)
    }

    /// The EMA weights alone: all a sampling-only planner uses, so a shipped planner
    /// (`models/`: `checkpoint.json` and `ema.safetensors`) needs nothing else.
    fn load_ema_weights(&mut self, dir: &Path) -> Result<(), TrainError> {
        Self::load_store(dir, "ema.safetensors", &mut self.ema_vs)
    }

    fn load_store(dir: &Path, file: &str, vs: &mut nn::VarStore) -> Result<(), TrainError> {
        let path = dir.join(file);
        if !path.exists() {
            return Err(TrainError::Checkpoint {
                path,
                message: "missing (a checkpoint holds checkpoint.json and ema.safetensors, \
                          and model.safetensors and optimizer.safetensors to resume)"
                    .into(),
            });
        }
        vs.load(&path).map_err(|e| {
            // libtorch appends a C++ backtrace: keep its first line, the reason.
            let text = e.to_string();
            let reason = text.lines().next().unwrap_or("").trim();
            TrainError::Checkpoint {
                path: path.clone(),
                message: format!(
                    "cannot load weights: {reason} (the network checkpoint.json's `config.model` describes does not match this file)"
                ),
            }
        })
    }
}

fn ck(path: &Path, e: std::io::Error) -> TrainError {
    TrainError::Checkpoint {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}
