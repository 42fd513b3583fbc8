//! Safetensors files written atomically: a reader sees the old file or the complete new
//! one, and a failed write leaves nothing behind.

use std::path::Path;

use tch::Tensor;

/// Writes `tensors` to a temporary file beside `path` and renames it over `path`; on any
/// failure the temporary is removed. The error names no path (callers add theirs).
///
/// ```
/// let dir = tempfile::tempdir().unwrap();
/// let path = dir.path().join("x.safetensors");
/// ambient_nmp::tensor_file::write_atomic(&[("x", tch::Tensor::from_slice(&[1.0f32]))], &path)
///     .unwrap();
/// assert_eq!(tch::Tensor::read_safetensors(&path).unwrap().len(), 1);
/// ```
pub fn write_atomic<S: AsRef<str>>(tensors: &[(S, Tensor)], path: &Path) -> std::io::Result<()> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.tmp-{}", std::process::id()));
    let written = Tensor::write_safetensors(tensors, &tmp)
        .map_err(std::io::Error::other)
        .and_then(|()| std::fs::rename(&tmp, path));
    if written.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    written
}
