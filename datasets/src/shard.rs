//! Shard files: safetensors holding `start [N, dof]`, `goal [N, dof]`,
//! `plan [N, H, dof]`, `duration [N]` (f32) and `query_index [N]` (i64); arm datasets
//! add `start_class [N]` and `goal_class [N]` (i64, indices into the manifest's
//! `target_classes`).

use safetensors::tensor::{Dtype, SafeTensors, TensorView};
use sha2::{Digest, Sha256};
use std::collections::HashMap;
use std::path::Path;

use crate::error::DatasetError;

/// The samples of one shard, row-major.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ShardData {
    pub horizon: usize,
    pub dof: usize,
    /// `[N, dof]`
    pub start: Vec<f32>,
    /// `[N, dof]`
    pub goal: Vec<f32>,
    /// `[N, H, dof]`, with `plan[n, 0] = start[n]` and `plan[n, H-1] = goal[n]`.
    pub plan: Vec<f32>,
    /// `[N]`, seconds.
    pub duration: Vec<f32>,
    /// `[N]`: the query slot each sample answers; D_p and D_q share the query stream,
    /// so equal indices mean the same start and goal when both succeeded first time.
    pub query_index: Vec<i64>,
    /// `[N]` each, or both empty in a dataset without target classes (the maze): the
    /// class of each sample's start and goal, as indices into the manifest's
    /// `target_classes`.
    pub start_class: Vec<i64>,
    pub goal_class: Vec<i64>,
}

impl ShardData {
    pub fn new(horizon: usize, dof: usize) -> Self {
        Self {
            horizon,
            dof,
            ..Self::default()
        }
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.duration.len()
    }

    pub fn is_empty(&self) -> bool {
        self.duration.is_empty()
    }

    /// Whether the samples carry target classes.
    pub fn has_classes(&self) -> bool {
        !self.start_class.is_empty()
    }

    /// Appends one sample; `plan` is `[H, dof]` row-major (f64, stored as f32).
    pub fn push(&mut self, query_index: u64, plan: &[f64], duration: f64) {
        self.push_with_classes(query_index, plan, duration, None);
    }

    /// [`ShardData::push`] with the start and goal target classes; a shard's samples
    /// either all carry classes or none do.
    pub fn push_with_classes(
        &mut self,
        query_index: u64,
        plan: &[f64],
        duration: f64,
        classes: Option<[i64; 2]>,
    ) {
        assert_eq!(plan.len(), self.horizon * self.dof);
        assert!(
            self.is_empty() || self.has_classes() == classes.is_some(),
            "a shard's samples all carry classes or none do"
        );
        if let Some([a, b]) = classes {
            self.start_class.push(a);
            self.goal_class.push(b);
        }
        self.start
            .extend(plan[..self.dof].iter().map(|&v| v as f32));
        self.goal
            .extend(plan[plan.len() - self.dof..].iter().map(|&v| v as f32));
        self.plan.extend(plan.iter().map(|&v| v as f32));
        self.duration.push(duration as f32);
        self.query_index.push(query_index as i64);
    }

    /// The safetensors bytes (deterministic: fixed tensor set, one metadata key).
    pub fn to_bytes(&self) -> Vec<u8> {
        let n = self.len();
        let f32_bytes = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
        let start = f32_bytes(&self.start);
        let goal = f32_bytes(&self.goal);
        let plan = f32_bytes(&self.plan);
        let duration = f32_bytes(&self.duration);
        let i64_bytes = |v: &[i64]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
        let qi = i64_bytes(&self.query_index);
        let start_class = i64_bytes(&self.start_class);
        let goal_class = i64_bytes(&self.goal_class);
        let mut tensors = vec![
            ("start", view(Dtype::F32, vec![n, self.dof], &start)),
            ("goal", view(Dtype::F32, vec![n, self.dof], &goal)),
            (
                "plan",
                view(Dtype::F32, vec![n, self.horizon, self.dof], &plan),
            ),
            ("duration", view(Dtype::F32, vec![n], &duration)),
            ("query_index", view(Dtype::I64, vec![n], &qi)),
        ];
        if self.has_classes() {
            tensors.push(("start_class", view(Dtype::I64, vec![n], &start_class)));
            tensors.push(("goal_class", view(Dtype::I64, vec![n], &goal_class)));
        }
        let meta = HashMap::from([("format".to_string(), "ambient-dataset-shard/1".to_string())]);
        safetensors::serialize(tensors, &Some(meta)).expect("tensors serialise")
    }

    /// Parses shard bytes, checking every tensor's dtype and shape against
    /// `horizon`/`dof`; `path` names the file in errors.
    pub fn from_bytes(
        bytes: &[u8],
        horizon: usize,
        dof: usize,
        path: &Path,
    ) -> Result<Self, DatasetError> {
        let st = SafeTensors::deserialize(bytes).map_err(|e| DatasetError::Shard {
            path: path.to_path_buf(),
            message: format!("not a readable safetensors file: {e}"),
        })?;
        let n = st
            .tensor("duration")
            .map_err(|e| missing(path, "duration", e))?
            .shape()
            .first()
            .copied()
            .unwrap_or(0);
        let get = |name: &str, dtype: Dtype, shape: Vec<usize>| -> Result<Vec<u8>, DatasetError> {
            let t = st.tensor(name).map_err(|e| missing(path, name, e))?;
            if t.dtype() != dtype || t.shape() != shape.as_slice() {
                return Err(DatasetError::Shape {
                    path: path.to_path_buf(),
                    tensor: name.to_string(),
                    expected: format!("{dtype:?} {shape:?}"),
                    found: format!("{:?} {:?}", t.dtype(), t.shape()),
                });
            }
            Ok(t.data().to_vec())
        };
        let f32s = |b: Vec<u8>| -> Vec<f32> {
            b.chunks_exact(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect()
        };
        let i64s = |b: Vec<u8>| -> Vec<i64> {
            b.chunks_exact(8)
                .map(|c| i64::from_le_bytes(c.try_into().expect("8 bytes")))
                .collect()
        };
        let has_classes = st.names().iter().any(|k| *k == "start_class");
        let (start_class, goal_class) = if has_classes {
            (
                i64s(get("start_class", Dtype::I64, vec![n])?),
                i64s(get("goal_class", Dtype::I64, vec![n])?),
            )
        } else {
            (Vec::new(), Vec::new())
        };
        Ok(Self {
            horizon,
            dof,
            start: f32s(get("start", Dtype::F32, vec![n, dof])?),
            goal: f32s(get("goal", Dtype::F32, vec![n, dof])?),
            plan: f32s(get("plan", Dtype::F32, vec![n, horizon, dof])?),
            duration: f32s(get("duration", Dtype::F32, vec![n])?),
            query_index: i64s(get("query_index", Dtype::I64, vec![n])?),
            start_class,
            goal_class,
        })
    }

    /// Reads a shard file.
    pub fn read(path: &Path, horizon: usize, dof: usize) -> Result<(Self, String), DatasetError> {
        let bytes = std::fs::read(path).map_err(DatasetError::io(path))?;
        let hash = sha256_hex(&bytes);
        Ok((Self::from_bytes(&bytes, horizon, dof, path)?, hash))
    }
}

fn missing(path: &Path, name: &str, e: safetensors::SafeTensorError) -> DatasetError {
    DatasetError::Shard {
        path: path.to_path_buf(),
        message: format!("tensor `{name}`: {e}"),
    }
}

fn view(dtype: Dtype, shape: Vec<usize>, data: &[u8]) -> TensorView<'_> {
    TensorView::new(dtype, shape, data).expect("shape matches data")
}

/// `sha256:<hex>` of `bytes`.
pub fn sha256_hex(bytes: &[u8]) -> String {
    format!(
        "sha256:{}",
        ambient_scenes::maze::hex(&Sha256::digest(bytes))
    )
}

/// File name of shard `k`.
pub fn shard_file_name(k: usize) -> String {
    format!("shard-{k:05}.safetensors")
}
