"""Times the PyTorch reference U-Net: one AdamW training step and DDIM sampling.

usage: python bench_unet.py CONFIG.json HORIZON BATCH SAMPLES DDIM_STEPS REPEATS
Prints {"train_step_s": median, "ddim_s": median} for 2 threads, as the Rust bench
(`ambient bench nmp`) runs it. Importable: `median_time` is the timing rule every
reference benchmark here uses.
"""
import json
import os
import statistics
import sys
import time

import torch

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from ambient_ref.probe_denoiser import alpha_bars  # noqa: E402
from ambient_ref.unet import from_config  # noqa: E402

# The cosine schedule's step count, as the Rust side's default.
SCHEDULE_STEPS = 100


def median_time(fn, repeats):
    """Median wall time (s) of `repeats` calls of `fn`, after one untimed warm-up call
    (libtorch picks its kernels on the first call)."""
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main(argv):
    cfg = json.load(open(argv[0]))
    h, batch, samples, ddim_steps, repeats = (int(v) for v in argv[1:6])
    torch.set_num_threads(2)
    dof = cfg["dof"]
    torch.manual_seed(0)
    model = from_config(cfg, 2 * dof)
    opt = torch.optim.AdamW(model.parameters(), lr=1e-4, betas=(0.95, 0.999), weight_decay=1e-6)
    x = torch.randn(batch, dof, h)
    t = torch.randint(0, SCHEDULE_STEPS, (batch,))
    c = torch.randn(batch, 2 * dof)
    target = torch.randn(batch, dof, h)

    def train_step():
        opt.zero_grad()
        loss = torch.nn.functional.mse_loss(model(x, t, c), target)
        loss.backward()
        opt.step()

    abar = alpha_bars(SCHEDULE_STEPS)
    cs = torch.randn(samples, 2 * dof)

    def ddim():
        with torch.no_grad():
            xs = torch.randn(samples, dof, h)
            ratio = SCHEDULE_STEPS // ddim_steps
            for ts in reversed([i * ratio for i in range(ddim_steps)]):
                eps = model(xs, torch.full((samples,), ts), cs)
                a = abar[ts]
                x0 = ((xs - eps * (1 - a) ** 0.5) / a**0.5).clamp(-1, 1)
                ap = abar[ts - ratio] if ts >= ratio else 1.0
                xs = x0 * ap**0.5 + eps * (1 - ap) ** 0.5
            return xs

    print(
        json.dumps(
            {"train_step_s": median_time(train_step, repeats), "ddim_s": median_time(ddim, repeats)}
        )
    )


if __name__ == "__main__":
    if len(sys.argv) != 7:
        sys.exit(__doc__)
    main(sys.argv[1:])
