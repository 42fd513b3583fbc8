"""How far a checkpoint's U-Net is from this machine's arithmetic floor (diagnostic).

usage: python unet_flops.py CHECKPOINT_DIR [--batch 100] [--horizon H] [--calls 10]
                            [--threads 2] [--repeats 5]

Counts the FLOPs of one network call at the given batch with PyTorch's own counter
(`torch.utils.flop_counter`: every convolution and matrix product of
python/ambient_ref/unet.py, the Rust model's twin; the normalisations, activations and
additions are left out, so the count is a lower bound on the work), times that call
on the reference (libtorch's CPU kernels, as the Rust model runs them), and times a
large square fp32 matrix product on the same threads: the rate libtorch reaches on this
machine when nothing but arithmetic limits it. It prints the call's FLOPs, its measured
time and rate, and the floor of `calls` calls (DDIM-10: 10) at the matrix product's
rate, i.e. the least time sampling `batch` plans could take here however well the
convolutions were written. Full-plan checkpoints only.
"""

import json
import os
import sys

import torch
from torch.utils.flop_counter import FlopCounterMode

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from ambient_ref.bench_unet import median_time  # noqa: E402
from ambient_ref.probe_denoiser import load  # noqa: E402


def count_flops(model, *args):
    """FLOPs of `model(*args)` by PyTorch's own counter (its convolutions and matrix
    products, 2 per multiply-add; normalisations and activations are not counted)."""
    with torch.no_grad(), FlopCounterMode(display=False) as counter:
        model(*args)
    return counter.get_total_flops()


def gemm_rate(threads, n=2048, repeats=5):
    """FLOP/s of an n x n fp32 matrix product on `threads` threads (2 n^3 FLOPs each)."""
    torch.set_num_threads(threads)
    a, b = torch.randn(n, n), torch.randn(n, n)
    return 2 * n**3 / median_time(lambda: a @ b, repeats)


def main():
    args = sys.argv[1:]
    if not args or args[0].startswith("-"):
        sys.exit(__doc__)
    ckpt = args.pop(0)
    opts = {"--batch": 100, "--horizon": None, "--calls": 10, "--threads": 2, "--repeats": 5}
    while args:
        k = args.pop(0)
        if k not in opts or not args:
            sys.exit(f"unknown or incomplete option {k}\n{__doc__}")
        opts[k] = int(args.pop(0))
    meta, cfg, model = load(ckpt)
    if cfg.get("policy", {"kind": "full_plan"})["kind"] != "full_plan":
        sys.exit(f"{ckpt}: a chunk policy; unet_flops.py measures full-plan checkpoints")
    dof = meta["dof"]
    horizon = opts["--horizon"] or meta.get("horizon")
    if horizon is None:
        sys.exit(f"{ckpt}/checkpoint.json has no horizon; pass --horizon")
    torch.set_num_threads(opts["--threads"])
    b = opts["--batch"]
    x = torch.randn(b, dof, horizon)
    steps = torch.full((b,), 50, dtype=torch.long)
    cond = torch.randn(b, 2 * dof)
    flops = count_flops(model, x, steps, cond)
    with torch.no_grad():
        call = median_time(lambda: model(x, steps, cond), opts["--repeats"])
    rate = gemm_rate(opts["--threads"])
    calls = opts["--calls"]
    json.dump({
        "checkpoint": ckpt,
        "batch": b,
        "horizon": horizon,
        "threads": opts["--threads"],
        "parameters": sum(p.numel() for p in model.parameters()),
        "flops_per_call": flops,
        "call_s": call,
        "call_flop_per_s": flops / call,
        "gemm_flop_per_s": rate,
        "calls": calls,
        "sampling_s": calls * call,
        "floor_s": calls * flops / rate,
    }, sys.stdout, indent=1)


if __name__ == "__main__":
    main()
