//! The Rust U-Net against an independent PyTorch implementation (python/ambient_ref),
//! fed the same safetensors weights: outputs agree to 1e-5.

use std::path::PathBuf;
use std::process::Command;

use ambient_nmp::unet::{ConditionalUnet1D, UnetConfig};
use tch::{nn, Device, Kind, Tensor};

fn venv_python() -> PathBuf {
    let venv = std::env::var_os("AMBIENT_VENV")
        .or_else(|| std::env::var_os("VIRTUAL_ENV"))
        .expect("run through `cargo xtask test` (needs the venv with torch)");
    PathBuf::from(venv).join("bin").join("python")
}

#[test]
fn rust_unet_matches_the_pytorch_reference() {
    let dir = tempfile::tempdir().unwrap();
    let script =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../python/ambient_ref/check_unet.py");
    for (cfg, h) in [
        (
            UnetConfig {
                dof: 2,
                down_dims: vec![32, 64, 128],
                step_embed_dim: 64,
                ..UnetConfig::default()
            },
            64,
        ),
        (
            UnetConfig {
                dof: 7,
                ..UnetConfig::default()
            },
            32,
        ),
        (
            UnetConfig {
                dof: 3,
                down_dims: vec![16, 32],
                step_embed_dim: 16,
                cond_predict_scale: false,
                ..UnetConfig::default()
            },
            16,
        ),
    ] {
        tch::manual_seed(5);
        let vs = nn::VarStore::new(Device::Cpu);
        let cond_dim = 2 * cfg.dof;
        let net = ConditionalUnet1D::new(&vs.root(), &cfg, cond_dim);
        // Move every bias and norm parameter off its initial value, so a swapped or
        // unused parameter cannot hide.
        tch::no_grad(|| {
            for (_, mut v) in vs.variables() {
                let _ = v.g_add_(&(v.randn_like() * 0.1));
            }
        });
        let x = Tensor::randn([5, cfg.dof, h], (Kind::Float, Device::Cpu));
        let t = Tensor::from_slice(&[0i64, 3, 17, 64, 99]);
        let c = Tensor::randn([5, cond_dim], (Kind::Float, Device::Cpu));
        let y = tch::no_grad(|| net.forward(&x, &t, &c));
        let w = dir.path().join("w.safetensors");
        vs.save(&w).unwrap();
        let io = dir.path().join("io.safetensors");
        Tensor::write_safetensors(&[("x", x), ("t", t), ("cond", c), ("y", y)], &io).unwrap();
        let cfg_path = dir.path().join("cfg.json");
        std::fs::write(&cfg_path, serde_json::to_string(&cfg).unwrap()).unwrap();
        let out = Command::new(venv_python())
            .arg(&script)
            .arg(&cfg_path)
            .arg(&w)
            .arg(&io)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let diff = r["max_abs_diff"].as_f64().unwrap();
        assert!(
            r["max_abs"].as_f64().unwrap() > 0.1,
            "outputs are not trivially zero"
        );
        assert!(diff < 1e-5, "{cfg:?}: Rust and PyTorch differ by {diff}");
    }
}
