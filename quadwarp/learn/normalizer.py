"""Running mean / std observation normalizer that lives inside the policy, so checkpoints carry it."""

from __future__ import annotations

import torch
from torch import nn


class RunningNormalizer(nn.Module):
    """``(x - mean) / std`` with statistics merged from batches (Chan's parallel Welford update).

    The statistics are buffers: they move with ``.to(device)``, are saved in ``state_dict``
    and are only updated by an explicit :meth:`update` while the module is in training mode,
    so ``eval()`` freezes them. Under ``torch.distributed`` the batch moments are summed over
    all ranks first, so every rank keeps the same statistics.
    """

    def __init__(self, shape: tuple[int, ...] | int, eps: float = 1e-2, clip: float = 5.0,
                 eps_on: str = "variance"):
        super().__init__()
        shape = (shape,) if isinstance(shape, int) else tuple(shape)
        self.eps = eps
        """Keeps near-constant inputs finite: added to the variance before the square root (``eps_on="variance"``,
        ``sqrt(var + eps)``) or to the std (``"std"``, ``std + eps``, as rsl_rl's EmpiricalNormalization)."""
        if eps_on not in ("variance", "std"):
            raise ValueError(f"normalizer eps_on must be 'variance' or 'std', got {eps_on!r}")
        self.eps_on = eps_on
        if clip < 0:
            raise ValueError(f"normalizer clip must be >= 0 (0: no clamp), got {clip}")
        self.clip = float(clip)
        """Normalized values are clamped to [-clip, clip]; 0: not clamped."""
        self.register_buffer("mean", torch.zeros(shape, dtype=torch.float64))
        """Running mean. Shape: ``shape``; float64 so long runs do not drift."""
        self.register_buffer("var", torch.ones(shape, dtype=torch.float64))
        """Running (population) variance. Shape: ``shape``."""
        self.register_buffer("count", torch.zeros((), dtype=torch.float64))
        """Number of samples merged so far."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Normalized ``x``. Shape: (..., *shape), same as the input."""
        var = self.var.to(x.dtype)
        std = torch.sqrt(var + self.eps) if self.eps_on == "variance" else torch.sqrt(var) + self.eps
        out = (x - self.mean.to(x.dtype)) / std
        return out.clamp(-self.clip, self.clip) if self.clip > 0 else out

    @torch.no_grad()
    def update(self, x: torch.Tensor) -> None:
        """Merge a batch of samples ``x`` (shape (..., *shape)) into the statistics; no-op in eval mode."""
        if not self.training:
            return
        x = x.detach().reshape(-1, *self.mean.shape).to(torch.float64)
        n: float | torch.Tensor = float(x.shape[0])
        s1, s2 = x.sum(0), (x * x).sum(0)
        if torch.distributed.is_available() and torch.distributed.is_initialized():
            # sums (not means) so ranks with different batch sizes weigh correctly
            flat = torch.cat([torch.full((1,), n, dtype=torch.float64, device=x.device), s1.reshape(-1),
                              s2.reshape(-1)])
            torch.distributed.all_reduce(flat)
            n, s1, s2 = flat[0], flat[1:1 + s1.numel()].view_as(s1), flat[1 + s1.numel():].view_as(s2)
            if n <= 0:  # every rank's batch empty (a host sync, in distributed runs only)
                return
        elif n == 0:  # the count is a host number here: no sync
            return
        batch_mean = s1 / n
        batch_var = (s2 / n - batch_mean ** 2).clamp_min(0.0)
        total = self.count + n
        delta = batch_mean - self.mean
        self.mean += delta * (n / total)
        self.var.copy_((self.var * self.count + batch_var * n + delta ** 2 * self.count * n / total) / total)
        self.count.copy_(total)

    def extra_repr(self) -> str:
        return f"shape={tuple(self.mean.shape)}, clip={self.clip}, eps_on={self.eps_on}"
