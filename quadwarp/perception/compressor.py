"""The terrain compressor: a small UNet from occupancy grids (bins as channels over XY) to 3-layer relative heights.

``train(cfg)`` fits it with an L1 loss (AdamW, cosine LR, occupancy augmentation) and writes
``runs/compressor/<time>/`` (config.json, metrics.csv, last.pt, best.pt: the epoch of lowest MAE on held-out train
terrains, never on the test split; checkpoints load with ``torch.load(weights_only=True)``).
``evaluate(checkpoint, data_dir)`` reports MAE per layer and overall on both splits, MAE on cells the sensor never
hit, and inference time for 4096 grids, through the fast inference path of ``inference.FastCompressor`` (folded
BatchNorm, channels_last, bf16, CUDA graph).
"""

from __future__ import annotations

import csv
import json
import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import torch
from torch import nn
from torch.nn import functional as F

from ..fileio import atomic_torch_save
from .augment import AugmentConfig, augment
from .dataset import load_split, validation_rows
from .inference import FastCompressor, inference_ms, resolve_precision


def _block(cin: int, cout: int) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(cin, cout, 3, padding=1, bias=False), nn.BatchNorm2d(cout), nn.ReLU(inplace=True),
                         nn.Conv2d(cout, cout, 3, padding=1, bias=False), nn.BatchNorm2d(cout), nn.ReLU(inplace=True))


STEMS = ("none", "1x1")
"""First layer of ``TerrainCompressor``: "none" (the first 3x3 block reads the bins) or "1x1" (a 1x1 conv compresses
the bins to ``width`` channels before it)."""


class TerrainCompressor(nn.Module):
    """UNet-like net, two downsamplings (20 x 10 -> 10 x 5 -> 5 x 3): occupancy (B, bins, nx, ny) -> (B, layers, nx, ny)
    heights relative to z_ref [m].

    ``stem="1x1"`` puts a 1x1 conv + BN + ReLU (bins -> width) before the first 3x3 block, so the first 3x3 conv
    reads ``width`` channels instead of the bins: per cell ``bins * w + 9 * w * w`` instead of ``9 * bins * w``
    multiply-adds. ``stem="none"`` is the original net (the shipped checkpoint's)."""

    def __init__(self, bins: int = 100, layers: int = 3, width: int = 64, height_prior: float = 1.0,
                 stem: str = "none"):
        super().__init__()
        if stem not in STEMS:
            raise ValueError(f"stem must be one of {STEMS}, got {stem!r}")
        if min(bins, layers, width) < 1:
            raise ValueError(f"bins, layers and width must be >= 1, got {bins}, {layers}, {width}")
        self.config = {"bins": bins, "layers": layers, "width": width, "height_prior": height_prior, "stem": stem}
        """Constructor arguments."""
        self.bins, self.layers = bins, layers
        w = width
        self.stem = None if stem == "none" else nn.Sequential(
            nn.Conv2d(bins, w, 1, bias=False), nn.BatchNorm2d(w), nn.ReLU(inplace=True))
        self.enc1 = _block(bins if self.stem is None else w, w)
        self.enc2 = _block(w, 2 * w)
        self.enc3 = _block(2 * w, 4 * w)
        self.dec2 = _block(4 * w + 2 * w, 2 * w)
        self.dec1 = _block(2 * w + w, w)
        self.head = nn.Conv2d(w, layers, 1)
        nn.init.zeros_(self.head.weight)
        nn.init.constant_(self.head.bias, height_prior)  # start at the nominal ground height

    def forward(self, occ: torch.Tensor) -> torch.Tensor:
        x = occ.to(self.head.weight.dtype)  # 0/1 grids in the weights' dtype (a bf16 copy takes bf16 directly)
        if self.stem is not None:
            x = self.stem(x)
        x1 = self.enc1(x)
        x2 = self.enc2(F.max_pool2d(x1, 2, ceil_mode=True))
        x3 = self.enc3(F.max_pool2d(x2, 2, ceil_mode=True))
        y2 = self.dec2(torch.cat([F.interpolate(x3, size=x2.shape[-2:], mode="nearest"), x2], 1))
        y1 = self.dec1(torch.cat([F.interpolate(y2, size=x1.shape[-2:], mode="nearest"), x1], 1))
        return self.head(y1)


@dataclass
class TrainConfig:
    """Compressor training run."""

    data: str = "data/compressor"
    """Dataset directory (``quadwarp compressor dataset``)."""
    out: str = "runs/compressor"
    """Run root; each run writes to <out>/<time>/."""
    epochs: int = 30
    """Passes over the training split."""
    batch_size: int = 256
    """Grids per step."""
    lr: float = 2e-3
    """Peak learning rate (cosine decay to 1 % of it)."""
    weight_decay: float = 1e-4
    """AdamW weight decay."""
    width: int = 64
    """Channels of the first UNet level."""
    stem: str = "none"
    """First layer: "none" (3x3 block from the bins, the shipped net) or "1x1" (1x1 conv bins -> width first)."""
    device: str = "cpu"
    """Torch device: cpu or cuda."""
    seed: int = 0
    """Seed of initialisation, batching and augmentation."""
    val_fraction: float = 0.05
    """Train-split terrains held out for validation (whole terrains, the last ones): ``best.pt`` is the epoch of
    lowest validation MAE, so the test split is never used to pick the checkpoint. 0: no validation, best.pt is the
    last epoch."""
    augment: bool = True
    """Apply occupancy augmentation to training batches."""
    aug: AugmentConfig = field(default_factory=AugmentConfig)
    """Augmentation strengths."""


def _torch_device(name: str) -> torch.device:
    if name.startswith("cuda") and not torch.cuda.is_available():
        raise ValueError(f"torch device {name!r} requested but CUDA is not available")
    return torch.device(name)


def _to_device(data: dict, device: torch.device) -> dict[str, torch.Tensor]:
    return {k: torch.from_numpy(v).to(device) for k, v in data.items()}


@torch.no_grad()
def _errors(predict: Callable[[torch.Tensor], torch.Tensor], data: dict[str, torch.Tensor], batch: int = 4096
            ) -> dict[str, float]:
    """MAE [m] per layer, overall and on hidden cells of ``predict`` (a model, put in eval mode, or a
    ``FastCompressor``) over ``data`` in batches of ``batch``."""
    if isinstance(predict, nn.Module):
        predict.eval()
    n = data["occupancy"].shape[0]
    err_sum = torch.zeros(data["maps"].shape[1], device=data["maps"].device, dtype=torch.float64)
    hid_sum, hid_n = 0.0, 0
    for i in range(0, n, batch):
        pred = predict(data["occupancy"][i:i + batch])
        e = (pred.float() - data["maps"][i:i + batch]).abs()
        err_sum += e.sum(dim=(0, 2, 3)).double()
        hidden = data["visible"][i:i + batch] == 0
        hid_sum += float(e.mean(dim=1)[hidden].sum())
        hid_n += int(hidden.sum())
    cells = n * data["maps"].shape[2] * data["maps"].shape[3]
    per = (err_sum / cells).tolist()
    out = {f"mae_layer{k}": v for k, v in enumerate(per)}
    out["mae"] = sum(per) / len(per)
    out["mae_hidden"] = hid_sum / hid_n if hid_n else float("nan")
    out["hidden_fraction"] = hid_n / cells
    return out


def train(cfg: TrainConfig, log=print) -> Path:
    """Train a compressor on ``cfg.data``; returns the run directory."""
    if cfg.stem not in STEMS:
        raise ValueError(f"stem must be one of {STEMS}, got {cfg.stem!r}")
    device = _torch_device(cfg.device)
    torch.manual_seed(cfg.seed)
    arrays = load_split(cfg.data, "train")
    n_val = validation_rows(cfg.data, arrays["occupancy"].shape[0], cfg.val_fraction)
    n_fit = arrays["occupancy"].shape[0] - n_val
    tr = _to_device({k: v[:n_fit] for k, v in arrays.items()}, device)
    va = _to_device({k: v[n_fit:] for k, v in arrays.items()}, device) if n_val else None
    te = _to_device(load_split(cfg.data, "test"), device)
    log(f"{n_fit} training pairs, {n_val} validation pairs (held-out train terrains), "
        f"{te['occupancy'].shape[0]} test pairs")
    bins = tr["occupancy"].shape[1]
    model_cfg = {"bins": bins, "layers": tr["maps"].shape[1], "width": cfg.width, "stem": cfg.stem}
    model = TerrainCompressor(**model_cfg).to(device)
    # fused on CUDA: one kernel for the whole update
    opt = torch.optim.AdamW(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay, fused=device.type == "cuda")
    n = tr["occupancy"].shape[0]
    steps_per_epoch = max(1, math.ceil(n / cfg.batch_size))
    total = cfg.epochs * steps_per_epoch
    sched = torch.optim.lr_scheduler.LambdaLR(
        opt, lambda s: 0.01 + 0.99 * 0.5 * (1 + math.cos(math.pi * min(s, total) / total)))
    run = Path(cfg.out) / time.strftime("%Y%m%d-%H%M%S")
    run.mkdir(parents=True, exist_ok=True)
    (run / "config.json").write_text(json.dumps(asdict(cfg), indent=1))
    gen = torch.Generator(device=device)
    gen.manual_seed(cfg.seed)
    best, t0, step = float("inf"), time.time(), 0
    with open(run / "metrics.csv", "w", newline="") as fcsv:
        writer = csv.writer(fcsv)
        writer.writerow(["epoch", "step", "train_l1", "val_mae", "test_mae", "test_mae_hidden", "lr", "time_s"])
        for epoch in range(1, cfg.epochs + 1):
            model.train()
            perm = torch.randperm(n, generator=gen, device=device)
            loss_sum = torch.zeros((), dtype=torch.float64, device=device)  # summed on the device: no sync a step
            for i in range(0, n, cfg.batch_size):
                idx = perm[i:i + cfg.batch_size]
                occ = tr["occupancy"][idx]
                if cfg.augment:
                    occ = augment(occ, cfg.aug, generator=gen)
                loss = F.l1_loss(model(occ), tr["maps"][idx])
                opt.zero_grad(set_to_none=True)
                loss.backward()
                opt.step()
                sched.step()
                step += 1
                loss_sum += loss.detach().double() * len(idx)
            metrics = _errors(model, te)  # the curve only: checkpoints are picked on validation
            val = _errors(model, va)["mae"] if va is not None else float("nan")
            row = [epoch, step, float(loss_sum) / n, val, metrics["mae"], metrics["mae_hidden"],
                   sched.get_last_lr()[0], time.time() - t0]
            writer.writerow(row)
            fcsv.flush()
            ckpt = {"model": model.state_dict(), "model_cfg": model_cfg, "epoch": epoch, "val_mae": val,
                    "test_mae": metrics["mae"], "train_config": json.loads(json.dumps(asdict(cfg)))}
            atomic_torch_save(ckpt, run / "last.pt")
            if va is None or val < best:  # without validation, best.pt is the last epoch
                best = val
                atomic_torch_save(ckpt, run / "best.pt")
            log(f"epoch {epoch}/{cfg.epochs}: train L1 {row[2]:.4f} m, validation MAE {val:.4f} m, test MAE "
                f"{metrics['mae']:.4f} m (hidden {metrics['mae_hidden']:.4f}), {row[-1]:.1f} s")
    return run


def load_compressor(checkpoint: str | os.PathLike, device: str = "cpu") -> TerrainCompressor:
    """A compressor in eval mode from a checkpoint written by ``train`` (its ``model_cfg`` holds the constructor
    arguments; checkpoints from before ``stem`` existed get the default, "none")."""
    ckpt = torch.load(checkpoint, map_location=device, weights_only=True)
    model = TerrainCompressor(**ckpt["model_cfg"]).to(device)
    model.load_state_dict(ckpt["model"])
    return model.eval()


def _precisions(precision: str | Sequence[str] | None, device: torch.device) -> list[str]:
    if precision is None:  # on CUDA both, the deployed one (bf16) first
        return ["bf16", "fp32"] if device.type == "cuda" else ["fp32"]
    names = [precision] if isinstance(precision, str) else list(precision)
    if not names:
        raise ValueError("precision: expected at least one of fp32, bf16, auto")
    return list(dict.fromkeys(resolve_precision(p, device) for p in names))


def evaluate(checkpoint: str | os.PathLike, data_dir: str | os.PathLike, device: str = "cpu",
             timing_batch: int = 4096, precision: str | Sequence[str] | None = None, cuda_graph: bool = True,
             channels_last: bool = True, pad_channels: int = 0, compile: bool = False, log=print) -> dict:
    """MAE [m] per layer and overall on train and test, MAE on cells hidden from the sensor, and the inference
    time [ms] of one batch of ``timing_batch`` grids, for each precision (default: bf16 and fp32 on CUDA, fp32 on
    CPU), errors and time through the same ``FastCompressor`` path (``channels_last``, ``pad_channels`` and
    ``compile`` as there).

    ``by_precision`` holds each precision's errors, time (``inference_ms``; ``inference_ms_no_graph`` too when a
    CUDA graph was captured for ``timing_batch``) and optimizations; the top-level ``train``, ``test``,
    ``inference_ms_<timing_batch>`` and ``optimizations`` repeat the first precision's. ``plain_fp32_inference_ms_<b>``
    times the model as trained (eval mode, nothing folded, NCHW, fp32 (TF32 convs on CUDA, torch's default), timed
    before cudnn.benchmark is switched on), the path of earlier evaluations, for comparison."""
    dev = _torch_device(device)
    precisions = _precisions(precision, dev)
    splits = {split: load_split(data_dir, split) for split in ("train", "test")}  # a bad dataset fails first
    model = load_compressor(checkpoint, str(dev))
    data = {split: _to_device(arrays, dev) for split, arrays in splits.items()}
    x = (torch.rand(timing_batch, *data["test"]["occupancy"].shape[1:], device=dev) < 0.02).to(torch.uint8)
    repeats = 50 if dev.type == "cuda" else 2
    plain_ms = inference_ms(model, x, repeats)  # first, before FastCompressor turns cudnn.benchmark on
    by: dict[str, dict] = {}
    for p in precisions:
        fast = FastCompressor(model, dev, p, channels_last=channels_last, pad_channels=pad_channels, compile=compile)
        eager_ms = inference_ms(fast.eager, x, repeats)
        if cuda_graph:
            fast.capture(x, log)  # x is the graph's input; full error batches are copied into it and replayed
        res = {split: {"count": int(d["occupancy"].shape[0]), **_errors(fast, d, batch=timing_batch)}
               for split, d in data.items()}
        res["inference_ms"] = inference_ms(fast, x, repeats)
        if fast.graph is not None:
            res["inference_ms_no_graph"] = eager_ms
        res["optimizations"] = fast.optimizations()
        by[p] = res
    first = by[precisions[0]]
    return {"checkpoint": str(checkpoint), "data": str(data_dir), "device": str(dev), "model_cfg": model.config,
            "parameters": sum(t.numel() for t in model.parameters()), "timing_batch": timing_batch,
            "precision": precisions[0], "train": first["train"], "test": first["test"],
            f"inference_ms_{timing_batch}": first["inference_ms"], "optimizations": first["optimizations"],
            f"plain_fp32_inference_ms_{timing_batch}": plain_ms, "by_precision": by}
