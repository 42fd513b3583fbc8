"""Times one training step of K member-batched maze U-Nets under alternative layer forms.

usage: python member_step_variants.py [--members K] [--threads T] [--repeats R]
                                      [--variants grouped,bmm,grouped-bf16] [--profile]

A PyTorch model with the layer structure of ambient_nmp::member_unet::MemberUnet at the
maze default (down dims 16/32/64, step embedding 64, kernel 5, 8 groups; plans [64, 2, 64]
per member, conditioned on start and goal): K members laid out member-major in the
channels, GroupNorm over K x 8 groups, Linear layers as batched matrix products. Weights
are random: this measures speed only, never training. Variants:

- grouped: convolutions as one grouped convolution per layer (what the Rust model does);
- bmm: convolutions as unfold + one batched matrix product over the members;
- grouped-bf16: grouped, under CPU autocast to bfloat16 (oneDNN uses AMX where present).

Each variant's step (forward, MSE, backward, AdamW) is timed in alternation with the
others, after 3 untimed steps each, and the medians printed as JSON, so the machine's
drift falls on every variant alike. --profile prints torch.profiler's table for grouped.
"""

import argparse
import json
import math
import time

import torch
import torch.nn.functional as F
from torch import nn

B, L, DOF = 64, 64, 2
DIMS, EMBED, KERNEL, GROUPS = [16, 32, 64], 64, 5, 8


def conv(x, w, b, k_members, stride, pad, bmm):
    """Per-member 1-D convolution of x [B, K*Cin, L] with w [K*Cout, Cin, k]."""
    if not bmm:
        return F.conv1d(x, w, b, stride, pad, 1, k_members)
    c_in, c_out, k = w.shape[1], w.shape[0] // k_members, w.shape[-1]
    n = x.shape[0]
    cols = (F.pad(x, (pad, pad)) if pad else x).unfold(2, k, stride)  # [B, K*Cin, Lout, k]
    l_out = cols.shape[2]
    cols = cols.reshape(n, k_members, c_in, l_out, k).permute(1, 0, 3, 2, 4)
    cols = cols.reshape(k_members, n * l_out, c_in * k)
    wm = w.reshape(k_members, c_out, c_in * k).transpose(1, 2)
    y = torch.baddbmm(b.view(k_members, 1, c_out), cols, wm)
    return y.reshape(k_members, n, l_out, c_out).permute(1, 0, 3, 2).reshape(n, k_members * c_out, l_out)


class MemberNet(nn.Module):
    def __init__(self, k, bmm):
        super().__init__()
        self.k, self.bmm = k, bmm
        self.p = nn.ParameterList()
        cond = EMBED + 2 * DOF
        dims = [DOF] + DIMS
        self.embed = [self.lin(EMBED, 4 * EMBED), self.lin(4 * EMBED, EMBED)]
        pairs = list(zip(dims[:-1], dims[1:]))
        self.down = [(self.res(a, b, cond), self.res(b, b, cond)) for a, b in pairs]
        self.downsample = [self.conv_p(b, b, 3) for _, b in pairs[:-1]]
        self.mid = [self.res(dims[-1], dims[-1], cond) for _ in range(2)]
        ups = list(reversed(pairs[1:]))
        self.up = [(self.res(2 * b, a, cond), self.res(a, a, cond)) for a, b in ups]
        self.upsample = [self.conv_p(a, a, 4) for a, _ in ups]
        self.final = (self.block(DIMS[0], DIMS[0]), self.conv_p(DIMS[0], DOF, 1))

    def param(self, *shape, scale=0.1):
        t = nn.Parameter(torch.randn(*shape) * scale)
        self.p.append(t)
        return t

    def lin(self, a, b):
        return self.param(self.k, a, b), self.param(self.k, 1, b)

    def conv_p(self, a, b, k):
        return self.param(self.k * b, a, k), self.param(self.k * b)

    def block(self, a, b):
        w, bias = self.conv_p(a, b, KERNEL)
        norm_w, norm_b = nn.Parameter(torch.ones(self.k * b)), nn.Parameter(torch.zeros(self.k * b))
        self.p.extend([norm_w, norm_b])
        return w, bias, norm_w, norm_b

    def res(self, a, b, cond):
        blocks = (self.block(a, b), self.block(b, b))
        return blocks, self.lin(cond, 2 * b), (self.conv_p(a, b, 1) if a != b else None), b

    def run_block(self, x, blk):
        w, b, nw, nb = blk
        y = conv(x, w, b, self.k, 1, KERNEL // 2, self.bmm)
        return F.mish(F.group_norm(y, self.k * GROUPS, nw, nb))

    def run_res(self, x, g, res):
        (b0, b1), (ew, eb), skip, c = res
        out = self.run_block(x, b0)
        e = torch.baddbmm(eb, F.mish(g), ew).view(self.k, B, 2, c).permute(2, 1, 0, 3)
        e = e.reshape(2, B, self.k * c, 1)
        out = self.run_block(e[0] * out + e[1], b1)
        return out + (x if skip is None else conv(x, skip[0], skip[1], self.k, 1, 0, self.bmm))

    def forward(self, x, t, c):
        half = EMBED // 2
        freqs = torch.exp(torch.arange(half) * -(math.log(10000.0) / (half - 1)))
        a = t.float()[..., None] * freqs
        emb = torch.cat([a.sin(), a.cos()], -1)
        (w1, b1), (w2, b2) = self.embed
        g = torch.cat([torch.baddbmm(b2, F.mish(torch.baddbmm(b1, emb, w1)), w2), c], -1)
        skips = []
        for i, (r1, r2) in enumerate(self.down):
            x = self.run_res(self.run_res(x, g, r1), g, r2)
            skips.append(x)
            if i < len(self.downsample):
                w, b = self.downsample[i]
                x = conv(x, w, b, self.k, 2, 1, self.bmm)
        for m in self.mid:
            x = self.run_res(x, g, m)
        for i, (r1, r2) in enumerate(self.up):
            s = skips.pop()
            n, _, length = x.shape
            x = torch.cat([x.view(n, self.k, -1, length), s.view(n, self.k, -1, length)], 2).view(n, -1, length)
            x = self.run_res(self.run_res(x, g, r1), g, r2)
            w, b = self.upsample[i]
            x = F.conv_transpose1d(x, w, b, 2, 1, 0, self.k)
        blk, (w, b) = self.final
        return conv(self.run_block(x, blk), w, b, self.k, 1, 0, self.bmm)


def stepper(k, variant):
    torch.manual_seed(0)
    net = MemberNet(k, variant == "bmm")
    opt = torch.optim.AdamW(net.parameters(), 1e-3)
    x, target = torch.randn(B, k * DOF, L), torch.randn(B, k * DOF, L)
    t, c = torch.randint(100, (k, B)), torch.randn(k, B, 2 * DOF)
    bf16 = variant.endswith("-bf16")

    def step():
        opt.zero_grad()
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
            y = net(x, t, c)
        (y.float() - target).square().mean().backward()
        opt.step()

    return step


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--members", type=int, default=14)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=9)
    ap.add_argument("--variants", default="grouped,bmm,grouped-bf16")
    ap.add_argument("--profile", action="store_true")
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    variants = a.variants.split(",")
    steps = {v: stepper(a.members, v) for v in variants}
    for _ in range(3):
        for s in steps.values():
            s()
    times = {v: [] for v in variants}
    for _ in range(a.repeats):
        for v, s in steps.items():
            t0 = time.perf_counter()
            s()
            times[v].append(time.perf_counter() - t0)
    median = {v: sorted(ts)[len(ts) // 2] for v, ts in times.items()}
    print(json.dumps({"members": a.members, "threads": a.threads, "repeats": a.repeats,
                      "s_per_step": median, "torch": torch.__version__}))
    if a.profile:
        from torch.profiler import profile
        with profile() as p:
            for _ in range(3):
                steps["grouped"]()
        print(p.key_averages().table(sort_by="self_cpu_time_total", row_limit=15))


if __name__ == "__main__":
    main()
