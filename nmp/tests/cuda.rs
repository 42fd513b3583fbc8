//! libtorch's CUDA backend is in the process once asked for: the pinned wheel's
//! `libtorch_cuda.so` loads, and a CUDA tensor then reaches its CUDA kernels (on a
//! machine without a GPU it fails there for want of a driver), where before libtorch's
//! dispatcher had no CUDA backend to send it to.

use ambient_nmp::cuda::{self, CudaSupport, LIBTORCH_CUDA};

/// Whether the torch this build links ships CUDA (the pinned wheel does).
fn torch_ships_cuda() -> bool {
    let cpu = cuda::mapped_path("libtorch_cpu.so").expect("libtorch_cpu.so is mapped");
    std::path::Path::new(&cpu)
        .with_file_name(LIBTORCH_CUDA)
        .exists()
}

fn cuda_tensor_error() -> Option<String> {
    tch::Tensor::f_zeros([2], (tch::Kind::Float, tch::Device::Cuda(0)))
        .err()
        .map(|e| e.to_string().lines().next().unwrap_or_default().to_string())
}

#[test]
fn asking_for_cuda_loads_libtorch_cuda_and_registers_its_backend() {
    // Touch libtorch first so libtorch_cpu.so is mapped.
    let _ = tch::Tensor::zeros([1], (tch::Kind::Float, tch::Device::Cpu));
    if !torch_ships_cuda() {
        eprintln!("this torch is CPU-only: nothing to load");
        assert!(!cuda::load().is_loaded());
        return;
    }
    let before = cuda_tensor_error();
    assert!(
        cuda::mapped_path(LIBTORCH_CUDA).is_none(),
        "not mapped before it is asked for"
    );
    match cuda::load() {
        CudaSupport::Loaded { library } => {
            assert!(library.ends_with(LIBTORCH_CUDA), "{library}");
            assert_eq!(
                cuda::mapped_path(LIBTORCH_CUDA).as_deref(),
                Some(library.as_str())
            );
        }
        CudaSupport::Unavailable { reason } => panic!("the wheel ships it, yet: {reason}"),
    }
    let after = cuda_tensor_error();
    eprintln!("CUDA tensor before loading: {before:?}\nafter: {after:?}");
    if cuda::device_count() > 0 {
        assert!(after.is_none(), "a GPU is visible, yet: {after:?}");
        return;
    }
    // The dispatcher's words for an operator with no kernel for a backend.
    let no_backend = "from the 'CUDA' backend";
    let before = before.expect("without the CUDA library a CUDA tensor fails");
    assert!(before.contains(no_backend), "{before}");
    let after = after.expect("no GPU here");
    assert!(
        !after.contains(no_backend),
        "the CUDA backend is still missing after loading: {after}"
    );
}
