"""Test-only PyTorch references for ambient's Rust diffusion planner."""
