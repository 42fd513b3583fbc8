"""The layouts `python/ambient_ref/member_step_variants.py` times (docs/BENCHMARKS.md) are
the same network: the batched-matmul convolutions compute what the grouped ones do, and
one member has the parameters of the reference U-Net (itself checked against the Rust
model by nmp/tests/reference.rs)."""

import os
import sys

import torch

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "ambient_ref"))
import member_step_variants as variants  # noqa: E402
from unet import ConditionalUnet1D  # noqa: E402


def test_batched_matmul_convolutions_equal_grouped_ones():
    k = 3
    torch.manual_seed(0)
    grouped = variants.MemberNet(k, bmm=False)
    torch.manual_seed(0)
    bmm = variants.MemberNet(k, bmm=True)
    x = torch.randn(variants.B, k * variants.DOF, variants.L)
    t = torch.randint(100, (k, variants.B))
    c = torch.randn(k, variants.B, 2 * variants.DOF)
    a, b = grouped(x, t, c), bmm(x, t, c)
    assert a.shape == (variants.B, k * variants.DOF, variants.L)
    assert torch.allclose(a, b, atol=1e-4), (a - b).abs().max()


def test_one_member_has_the_reference_unets_parameters():
    member = sum(p.numel() for p in variants.MemberNet(1, bmm=False).parameters())
    reference = ConditionalUnet1D(variants.DOF, 2 * variants.DOF, variants.DIMS, variants.EMBED,
                                  variants.KERNEL, variants.GROUPS)
    assert member == sum(p.numel() for p in reference.parameters())
