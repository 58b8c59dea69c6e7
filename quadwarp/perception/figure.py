"""A figure like the paper's Fig. 8: occupancy input, compressor prediction and ground truth on crawl, climb
and gap scenes that no training run saw (terrain seeds from the test range)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

SCENES = (("crawl", "boxes_crawl"), ("climb", "boxes_climb"), ("gap", "gap"))


def figure_samples(seed: int = 0, robots: int = 64, device: str = "cpu", frames: int = 20
                   ) -> dict[str, dict[str, np.ndarray]]:
    """One pair per scene: among the samples of its terrain whose sensor saw at least the median share of cells,
    the one whose ground truth has the most structure in view (cells off the local ground level, overhangs
    counting double), up to half the map. (Without the first condition the pick can be a robot whose scan saw
    nothing of the crop, which shows only that nothing can be inferred from nothing.)"""
    from .dataset import KINDS, DatasetConfig, generate_terrain_samples

    cfg = replace(DatasetConfig(), robots_per_terrain=robots, device=device, seed=seed, frames=frames)
    out = {}
    for name, kind in SCENES:
        # the test split's seeds start at seed * 1e7 + 5e6; kinds cycle with the seed, offset into that range
        terrain_seed = seed * 10_000_000 + 9_000_000 + KINDS.index(kind)
        s = generate_terrain_samples(terrain_seed, cfg)
        m = s["maps"]
        ground = np.median(m[:, 0], axis=(1, 2))[:, None, None]
        off = (np.abs(m[:, 0] - ground) > 0.1).mean(axis=(1, 2))
        over = (m[:, 1] - m[:, 0] > 0.05).mean(axis=(1, 2))
        seen = s["visible"].mean(axis=(1, 2))
        score = np.where(seen >= np.median(seen), np.minimum(off + 2 * over, 0.5) + 1e-3 * off, -np.inf)
        k = int(np.argmax(score))
        out[name] = {key: v[k] for key, v in s.items()}
    return out


def compressor_figure(checkpoint: str, out: str, seed: int = 0, device: str = "cpu", robots: int = 64,
                      frames: int = 20) -> Path:
    """Write the figure (PNG): per scene, the occupancy side view with true (solid) and predicted (dashed)
    layers along the robot's centre line, then the three true and the three predicted layers from above."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import torch

    from .compressor import load_compressor
    from .occupancy import OccupancySpec

    spec = OccupancySpec()
    model = load_compressor(checkpoint, device)
    samples = figure_samples(seed, robots=robots, device="cpu", frames=frames)
    fig, axes = plt.subplots(len(samples), 7, figsize=(18, 2.9 * len(samples)),
                             gridspec_kw={"width_ratios": [2.4, 1, 1, 1, 1, 1, 1]})
    colours = ("tab:green", "0.45", "tab:blue")
    for row, (name, s) in enumerate(samples.items()):
        occ = torch.from_numpy(s["occupancy"][None].astype(np.float32)).to(device)
        with torch.no_grad():
            pred = model(occ)[0].cpu().numpy()
        truth = s["maps"]
        nx, ny = truth.shape[1:]
        j = ny // 2
        x = (np.arange(nx) - (nx - 1) / 2) * spec.resolution
        side = s["occupancy"].max(axis=2)  # (bins, nx): any occupied voxel across the map's width
        ax = axes[row, 0]
        ax.imshow(side, origin="lower", aspect="auto", cmap="Greys", alpha=0.6,
                  extent=(x[0] - 0.05, x[-1] + 0.05, 0, spec.bins * spec.bin_height))
        for layer in range(3):
            ax.plot(x, truth[layer, :, j], "-", color=colours[layer], lw=2, label=f"truth layer {layer}")
            ax.plot(x, pred[layer, :, j], "--", color=colours[layer], lw=2, label=f"predicted layer {layer}")
        lo, hi = float(min(truth.min(), pred.min())) - 0.3, float(max(truth.max(), pred.max())) + 0.3
        ax.set_ylim(lo, hi)
        mae = float(np.abs(pred - truth).mean())
        ax.set_title(f"{name}: occupancy (grey) and layers, centre line; MAE {mae:.3f} m", fontsize=9)
        ax.set_xlabel("forward [m]")
        ax.set_ylabel("height above z_ref [m]")
        if row == 0:
            ax.legend(fontsize=6, ncol=2, loc="upper left")
        vmin, vmax = float(truth.min()), float(truth.max()) + 1e-3
        for k, (title, maps) in enumerate((("truth", truth), ("predicted", pred))):
            for layer in range(3):
                a = axes[row, 1 + 3 * k + layer]
                a.imshow(maps[layer].T, origin="lower", cmap="viridis", vmin=vmin, vmax=vmax)
                a.set_title(f"{title} layer {layer}", fontsize=8)
                a.set_xticks([])
                a.set_yticks([])
    fig.tight_layout()
    path = Path(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
