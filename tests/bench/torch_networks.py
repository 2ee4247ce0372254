"""The DeepMetaHandles networks in PyTorch, as the speed anchor `bench_nets_vs_torch.py` runs.

Written for this benchmark from the paper's and the authors' architecture: the same layers,
widths, BatchNorm and ReLU placement, max-pools and concatenation order as our candle networks
(rust/core/src/nets/model), so one training step does the same arithmetic in both. The
PointNet T-nets the authors build but never call are left out; they cost nothing at run time.

One stage per process, so that the peak resident memory it reports is the stage's own:

    python torch_networks.py --stage train_b8 --runs 2
"""

import argparse
import json
import resource
import statistics
import time

import torch
from torch import nn
from torch.nn import functional as F

HANDLES, CONTROL, POINTS = 15, 50, 4096


def layer(cin, cout, norm=True, relu=True):
    """A 1x1 convolution, then BatchNorm and ReLU unless switched off."""
    parts = [nn.Conv1d(cin, cout, 1)]
    if norm:
        parts.append(nn.BatchNorm1d(cout))
    if relu:
        parts.append(nn.ReLU())
    return nn.Sequential(*parts)


def stack(*layers):
    return nn.Sequential(*(layer(*spec) for spec in layers))


class Encoder(nn.Module):
    """PointNet: 3-64-128-128-512-1024 (the last without ReLU), max over points."""

    WIDTHS = (3, 64, 128, 128, 512, 1024)

    def __init__(self):
        super().__init__()
        w = self.WIDTHS
        self.layers = nn.ModuleList(layer(w[i], w[i + 1], relu=i < len(w) - 2) for i in range(len(w) - 1))

    def forward(self, cloud, per_point):
        h = cloud.transpose(1, 2)
        outputs = [h]
        for f in self.layers:
            h = f(h)
            outputs.append(h)
        glob = h.amax(dim=2)
        if not per_point:
            return glob
        n = cloud.shape[1]
        # xyz, the tiled global feature, every layer's output: 3 + 1024 + 1856 = 2883 channels
        features = torch.cat([outputs[0], glob[:, :, None].expand(-1, -1, n), *outputs[1:]], dim=1)
        return features, glob


def chamfer(a, b):
    """Per-cloud Chamfer distance with squared distances, both directions averaged: the nearest
    neighbours are found without autograd, then the chosen pairs' distances carry the gradient
    (the same value and gradient as a dense distance-matrix minimum)."""
    with torch.no_grad():
        near_ab = torch.cdist(a, b).argmin(dim=2)
        near_ba = torch.cdist(b, a).argmin(dim=2)
    pick = lambda cloud, idx: torch.gather(cloud, 1, idx[:, :, None].expand(-1, -1, 3))  # noqa: E731
    return (a - pick(b, near_ab)).square().sum(-1).mean(1) + (b - pick(a, near_ba)).square().sum(-1).mean(1)


class MetaHandles(nn.Module):
    """MetaHandleNet (the basis and its ranges) with DeformNet (the target's coefficients)."""

    def __init__(self, handles=HANDLES):
        super().__init__()
        self.m = handles
        self.encoder = Encoder()
        self.point_mlp = stack((2883, 128), (128, 64), (64, 64))
        self.pair_mlp = stack((64 + 1 + 3, 64), (64, 64, True, False))
        self.basis_mlp = stack((64 + 3, 256), (256, 512), (512, 3 * handles, False, False))
        self.range_mlp = stack((64 + 3 + 3, 32), (32, 16), (16, 2, False, False))
        self.target_mlp = stack((64 + 2048 + 3, 256), (256, 128), (128, 128))
        self.handle_mlp = stack((128 + 3 + 3, 256), (256, 128), (128, 128, True, False))
        self.coefficient_mlp = stack((128 + 2, 64), (64, 32), (32, 1, False, False))

    def forward(self, source, target, control, weights):
        b, n, _ = source.shape
        k, m = control.shape[1], self.m
        per_point, source_global = self.encoder(source, per_point=True)
        target_global = self.encoder(target, per_point=False)
        f = self.point_mlp(per_point)  # B 64 N
        # each control point sees every point's feature, its own weight column and its position
        pairs = torch.cat(
            [
                f[:, None].expand(-1, k, -1, -1),
                weights.transpose(1, 2)[:, :, None],
                control[..., None].expand(-1, -1, -1, n),
            ],
            dim=2,
        ).reshape(b * k, 68, n)
        key = self.pair_mlp(pairs).amax(dim=2, keepdim=True)  # BK 64 1
        position = control.reshape(b * k, 3, 1)
        # the basis keeps the authors' memory order: (B K, 3m) read as (B, 3K, m)
        basis = self.basis_mlp(torch.cat([key, position], 1)).reshape(b, k * 3, m).transpose(1, 2)
        basis = F.normalize(basis, dim=-1)  # B m 3K
        per_handle = basis.reshape(b, m, k, 3).transpose(2, 3)  # B m 3 K
        # ranges: per handle, max over control points of [feature, position, handle offset]
        key_m = key.reshape(b, k, 64, 1).expand(-1, -1, -1, m).transpose(1, 3)
        pos_m = control.reshape(b, k, 3, 1).expand(-1, -1, -1, m).transpose(1, 3)
        raw = self.range_mlp(torch.cat([key_m, pos_m, per_handle], 2).reshape(b * m, 70, k))
        raw = raw.amax(dim=2).reshape(b, m, 2) * 0.01
        low, high = -raw[..., 0], raw[..., 1]
        # the target's coefficients within each range
        both = torch.cat([source_global, target_global], 1)[:, None].expand(-1, k, -1).reshape(b * k, 2048, 1)
        t = self.target_mlp(torch.cat([key, both, position], 1))  # BK 128 1
        t = t.reshape(b, k, 128).transpose(1, 2)[:, None].expand(-1, m, -1, -1)
        ctrl = control.transpose(1, 2)[:, None].expand(-1, m, -1, -1)
        h = self.handle_mlp(torch.cat([t, per_handle, ctrl], 2).reshape(b * m, 134, k)).amax(dim=2, keepdim=True)
        h = torch.cat([h, torch.stack([low, high], -1).reshape(b * m, 2, 1)], 1)
        s = torch.sigmoid(self.coefficient_mlp(h)).reshape(b, m)
        coefficients = s * low + (1 - s) * high
        fitted = weights @ (control + (coefficients[:, None] @ basis).reshape(b, k, 3))
        return fitted, low, high, basis


def random_shapes(b):
    """Clouds in the unit cube around 0, control points drawn from the source, weight rows
    softmax(4 N(0, 1)), as `metahandles bench-nets` makes its own."""
    source, target = torch.rand(b, POINTS, 3) - 0.5, torch.rand(b, POINTS, 3) - 0.5
    control = source[:, torch.randperm(POINTS)[:CONTROL]].clone()
    weights = torch.softmax(4 * torch.randn(b, POINTS, CONTROL), dim=-1)
    return source, target, control, weights


def training_step(b):
    """Forward, the fitting and symmetry Chamfer losses, backward, Adam (lr 1e-4, as train.py)."""
    net = MetaHandles().train()
    source, target, control, weights = random_shapes(b)
    opt = torch.optim.Adam(net.parameters(), lr=1e-4)
    mirror = torch.tensor([-1.0, 1.0, 1.0])

    def step():
        opt.zero_grad(set_to_none=True)
        fitted, low, high, basis = net(source, target, control, weights)
        ratio = torch.rand(b, net.m)
        sample_coefficients = ratio * low + (1 - ratio) * high
        sample = weights @ (control + (sample_coefficients[:, None] @ basis).reshape(b, CONTROL, 3))
        loss = chamfer(fitted, target).mean() + chamfer(sample, sample * mirror).mean()
        loss.backward()
        opt.step()

    return step


def inference():
    net = MetaHandles().eval()
    shapes = random_shapes(1)

    def step():
        with torch.no_grad():
            net(*shapes)

    return step


def timed(step, warmup, runs):
    for _ in range(warmup):
        step()
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        step()
        times.append((time.perf_counter() - start) * 1e3)
    return {"ms": statistics.median(times), "min_ms": min(times), "runs": runs}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stage", required=True, help="infer_b1 or train_b<batch>")
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--threads", type=int, default=2)
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    torch.manual_seed(0)
    if a.stage == "infer_b1":
        result = timed(inference(), 2, a.runs)
    elif a.stage.startswith("train_b"):
        result = timed(training_step(int(a.stage[len("train_b") :])), 1, a.runs)
    else:
        ap.error(f"unknown stage {a.stage!r}")
    result["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    result["torch"] = torch.__version__
    print(json.dumps(result))


if __name__ == "__main__":
    main()
