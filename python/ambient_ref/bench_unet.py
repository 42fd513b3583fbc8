"""Times the PyTorch reference U-Net: one AdamW training step and DDIM sampling.

usage: python bench_unet.py CONFIG.json HORIZON BATCH SAMPLES DDIM_STEPS REPEATS
Prints {"train_step_s": median, "ddim_s": median} for 2 threads, as the Rust bench.
"""
import json
import os
import statistics
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import torch  # noqa: E402

from ambient_ref.unet import from_config  # noqa: E402

torch.set_num_threads(2)
cfg = json.load(open(sys.argv[1]))
h, batch, samples, ddim_steps, repeats = (int(v) for v in sys.argv[2:7])
dof = cfg["dof"]
torch.manual_seed(0)
model = from_config(cfg, 2 * dof)
opt = torch.optim.AdamW(model.parameters(), lr=1e-4, betas=(0.95, 0.999), weight_decay=1e-6)
x = torch.randn(batch, dof, h)
t = torch.randint(0, 100, (batch,))
c = torch.randn(batch, 2 * dof)
target = torch.randn(batch, dof, h)


def train_step():
    opt.zero_grad()
    loss = torch.nn.functional.mse_loss(model(x, t, c), target)
    loss.backward()
    opt.step()


# Cosine schedule alphas, as the Rust side.
import math  # noqa: E402

f = lambda s: math.cos((s + 0.008) / 1.008 * math.pi / 2) ** 2
abar, acc = [], 1.0
for i in range(100):
    acc *= 1 - min(1 - f((i + 1) / 100) / f(i / 100), 0.999)
    abar.append(acc)
cs = torch.randn(samples, 2 * dof)


def ddim():
    with torch.no_grad():
        xs = torch.randn(samples, dof, h)
        ratio = 100 // ddim_steps
        for ts in reversed([i * ratio for i in range(ddim_steps)]):
            eps = model(xs, torch.full((samples,), ts), cs)
            a = abar[ts]
            x0 = ((xs - eps * (1 - a) ** 0.5) / a ** 0.5).clamp(-1, 1)
            ap = abar[ts - ratio] if ts >= ratio else 1.0
            xs = x0 * ap ** 0.5 + eps * (1 - ap) ** 0.5
        return xs


def median_time(fn):
    fn()  # warm-up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


print(json.dumps({"train_step_s": median_time(train_step), "ddim_s": median_time(ddim)}))
