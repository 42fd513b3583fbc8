//! `ambient info`: what this build runs on — the torch it links, whether libtorch's
//! CUDA support loads, and the CUDA devices it sees.

use anyhow::Result;
use clap::Args;

use ambient_nmp::cuda::{self, CudaSupport};

#[derive(Args)]
pub struct InfoArgs {}

pub fn run(_: InfoArgs) -> Result<()> {
    println!("ambient {}", env!("CARGO_PKG_VERSION"));
    println!("torch: {}", cuda::TORCH_VERSION);
    println!(
        "libtorch: {}",
        cuda::mapped_path("libtorch_cpu.so").unwrap_or_else(|| "libtorch_cpu.so not mapped".into())
    );
    match cuda::load() {
        CudaSupport::Loaded { library } => println!("CUDA support: loaded ({library})"),
        CudaSupport::Unavailable { reason } => println!("CUDA support: unavailable ({reason})"),
    }
    println!("CUDA devices: {}", cuda::device_count());
    Ok(())
}
