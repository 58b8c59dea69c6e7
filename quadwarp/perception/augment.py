"""Occupancy augmentation (paper III-B): random clearing of points, Gaussian and impulsive noise; seeded, on torch."""

from __future__ import annotations

from dataclasses import dataclass

import torch


@dataclass(frozen=True)
class AugmentConfig:
    """Strengths of the occupancy augmentations."""

    drop_prob: float = 0.15
    """Fraction of occupied voxels cleared at random (missed returns)."""
    blobs: int = 2
    """Largest number of rectangular patches of columns cleared per grid (voids, as from occlusion)."""
    blob_max_cells: int = 4
    """Largest side of a cleared patch [cells]."""
    height_sigma_bins: float = 0.7
    """Standard deviation of the Gaussian vertical shift of each occupied voxel [bins]."""
    salt_prob: float = 0.002
    """Probability that an empty voxel becomes occupied (impulsive noise)."""


def augment(occ: torch.Tensor, cfg: AugmentConfig | None = None, seed: int | None = None,
            generator: torch.Generator | None = None) -> torch.Tensor:
    """A noisy copy of occupancy grids (B, bins, nx, ny) (any dtype, 0/1), same shape and dtype; deterministic
    for a given ``seed`` (or ``generator``)."""
    cfg = cfg or AugmentConfig()
    if occ.dim() != 4:
        raise ValueError(f"occupancy: expected (B, bins, nx, ny), got shape {tuple(occ.shape)}")
    if generator is None:
        generator = torch.Generator(device=occ.device)
        generator.manual_seed(0 if seed is None else int(seed))
    g = generator
    b, k, nx, ny = occ.shape
    x = occ > 0
    # Gaussian noise on heights: move every occupied voxel by a rounded Gaussian number of bins (dense over all
    # voxels, empty ones move nothing: no data-dependent shapes, so no host sync in a training step)
    if cfg.height_sigma_bins > 0:
        shift = torch.round(torch.randn(x.shape, generator=g, device=occ.device) * cfg.height_sigma_bins).long()
        kk = (torch.arange(k, device=occ.device)[None, :, None, None] + shift).clamp_(0, k - 1)
        moved = torch.zeros(x.shape, device=occ.device)
        x = moved.scatter_add_(1, kk, x.float()) > 0
    if cfg.drop_prob > 0:
        x &= torch.rand(x.shape, generator=g, device=occ.device) >= cfg.drop_prob
    if cfg.blobs > 0:
        keep = torch.ones((b, nx, ny), dtype=torch.bool, device=occ.device)
        ii = torch.arange(nx, device=occ.device)[None, :, None]
        jj = torch.arange(ny, device=occ.device)[None, None, :]
        n_blobs = torch.randint(0, cfg.blobs + 1, (b,), generator=g, device=occ.device)
        for t in range(cfg.blobs):
            ci = torch.randint(0, nx, (b, 1, 1), generator=g, device=occ.device)
            cj = torch.randint(0, ny, (b, 1, 1), generator=g, device=occ.device)
            hw = torch.randint(1, cfg.blob_max_cells + 1, (b, 2, 1, 1), generator=g, device=occ.device)
            inside = ((ii - ci).abs() * 2 < hw[:, 0]) & ((jj - cj).abs() * 2 < hw[:, 1])
            keep &= ~(inside & (n_blobs > t)[:, None, None])
        x &= keep[:, None]
    if cfg.salt_prob > 0:
        x |= torch.rand(x.shape, generator=g, device=occ.device) < cfg.salt_prob
    return x.to(occ.dtype)
