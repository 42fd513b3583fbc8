//! libtorch's CUDA support, loaded when a CUDA device is first asked for.
//!
//! The pinned torch wheel ships `libtorch_cuda.so`, but nothing in the link keeps it:
//! the linker drops a shared library no symbol of the binary needs (`--as-needed`, and
//! a `--no-as-needed` from a build script lands after torch-sys's libraries on the link
//! line, where it changes nothing). libtorch registers its CUDA backend from that
//! library's static initialisers, so without it `tch::Cuda::is_available()` is false on
//! any machine. Linking it unconditionally would make every CPU process map it and its
//! cuBLAS, cuDNN and NCCL dependencies (measured here: +0.35–1.3 s and +370 MB resident
//! per process start, on a test suite that starts the CLI hundreds of times), so
//! [`load`] opens it once, with `RTLD_GLOBAL`, the first time CUDA is asked about.
//!
//! ```
//! let support = ambient_nmp::cuda::load();
//! // Either the library was found (and the CUDA backend registered), or it says why not.
//! match support {
//!     ambient_nmp::cuda::CudaSupport::Loaded { library } => assert!(library.contains("torch_cuda")),
//!     ambient_nmp::cuda::CudaSupport::Unavailable { reason } => assert!(!reason.is_empty()),
//! }
//! ```

use std::ffi::{CStr, CString};
use std::sync::OnceLock;

/// The file name the loader searches for: `LD_LIBRARY_PATH`, then the binary's
/// `RUNPATH` (the build's libtorch directory, `ambient_build::emit_libtorch_rpath`).
pub const LIBTORCH_CUDA: &str = "libtorch_cuda.so";

/// The torch release this build was compiled against (its `torch/version.py`).
pub const TORCH_VERSION: &str = env!("AMBIENT_TORCH_VERSION");

/// Whether libtorch's CUDA backend is in this process.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum CudaSupport {
    /// `library` (the path the loader resolved) is mapped; CUDA devices, if any, are
    /// visible to `tch::Cuda`.
    Loaded { library: String },
    /// Not loaded; `reason` is the loader's message (a CPU-only torch has no
    /// `libtorch_cuda.so`).
    Unavailable { reason: String },
}

impl CudaSupport {
    pub fn is_loaded(&self) -> bool {
        matches!(self, Self::Loaded { .. })
    }
}

/// Loads [`LIBTORCH_CUDA`] once per process and says whether it is in.
pub fn load() -> &'static CudaSupport {
    static SUPPORT: OnceLock<CudaSupport> = OnceLock::new();
    SUPPORT.get_or_init(open)
}

fn open() -> CudaSupport {
    let name = CString::new(LIBTORCH_CUDA).expect("no NUL in the file name");
    // SAFETY: dlopen with a valid C string; the handle is kept for the process's life
    // (libtorch's registries point into the library), so it is never closed.
    let handle = unsafe { libc::dlopen(name.as_ptr(), libc::RTLD_NOW | libc::RTLD_GLOBAL) };
    if handle.is_null() {
        // SAFETY: dlerror returns null or a NUL-terminated message owned by libc.
        let reason = unsafe {
            let e = libc::dlerror();
            if e.is_null() {
                format!("{LIBTORCH_CUDA}: not found")
            } else {
                CStr::from_ptr(e).to_string_lossy().into_owned()
            }
        };
        return CudaSupport::Unavailable { reason };
    }
    CudaSupport::Loaded {
        library: mapped_path(LIBTORCH_CUDA).unwrap_or_else(|| LIBTORCH_CUDA.to_string()),
    }
}

/// The path of the first mapping of a file named `name` in this process
/// (`/proc/self/maps`), if any.
pub fn mapped_path(name: &str) -> Option<String> {
    let maps = std::fs::read_to_string("/proc/self/maps").ok()?;
    maps.lines()
        .filter_map(|l| l.split_whitespace().nth(5))
        .find(|p| p.rsplit('/').next() == Some(name))
        .map(str::to_string)
}

/// CUDA devices visible to libtorch, after [`load`] (0 where support is unavailable).
pub fn device_count() -> usize {
    if !load().is_loaded() || !tch::Cuda::is_available() {
        return 0;
    }
    tch::Cuda::device_count().max(0) as usize
}
