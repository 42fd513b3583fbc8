//! The diffusion planner for ambient: an open-loop, full-plan diffusion model trained
//! with the paper's three data recipes.
//!
//! - [`schedule`]: the variance-preserving `squaredcos_cap_v2` schedule (T = 100), with
//!   σ_t = sqrt(1 − ᾱ_t) and the one conversion between the paper's σ thresholds and
//!   diffusion steps.
//! - [`recipe`]: which sample each batch element trains on, and at which step — data
//!   filtering, co-training (weight α), Ambient (σ_tmin, σ_tmax, per dataset or per
//!   sample), and the "D_q only above t_min" ablation.
//! - [`sampler`]: the reverse process — DDIM (with a stochastic tail), DPM-Solver++ (2M)
//!   and DDPM — on leading, trailing, linspace or Karras timestep grids.
//! - [`policy`]: full plans (open-loop) or the paper's maze action chunks (closed-loop).
//! - [`distill`]: one- and two-call students trained to reproduce a planner's plans.

pub mod classifier;
pub mod cuda;
pub mod diffusion;
pub mod distill;
pub mod distill_config;
pub mod loss;
pub mod member_unet;
pub mod members;
pub mod narrow;
pub mod noise;
pub mod policy;
pub mod recipe;
pub mod sampler;
pub mod schedule;
pub mod spline_projection;
pub mod tensor_file;
pub mod timesteps;
pub mod train;
pub mod trainer;
pub mod unet;
