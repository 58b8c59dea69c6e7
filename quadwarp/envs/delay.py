"""Ring buffers that delay per-world signals by a per-world number of steps (action and map latency)."""

from __future__ import annotations

import torch


class DelayBuffer:
    """The last ``history`` values of a (N, *shape) signal; ``get(lag)`` returns each world's value from ``lag`` pushes ago.

    Preallocated once; ``push`` writes one slot in place. ``lag`` 0 is the value just pushed. The newest slot's index
    lives on the device, so ``push`` and ``get`` can be replayed from a CUDA graph.
    """

    def __init__(self, history: int, num_envs: int, shape: tuple[int, ...], device=None, dtype=torch.float32):
        if history < 1:
            raise ValueError(f"history must be >= 1, got {history}")
        self.history = int(history)
        self.buf = torch.zeros((self.history, num_envs, *shape), device=device, dtype=dtype)
        """Stored values, slot ``head`` the newest. Shape: (history, N, *shape)."""
        self.head = torch.zeros(1, dtype=torch.long, device=device)
        """Slot of the newest value. Shape: (1,)."""
        self._rows = torch.arange(num_envs, device=device)
        self.out = torch.zeros((num_envs, *shape), device=device, dtype=dtype)
        """Output of the last ``get``. Shape: (N, *shape)."""

    def push(self, x: torch.Tensor) -> None:
        """Store ``x`` (N, *shape) as the newest value."""
        self.head.add_(1).remainder_(self.history)
        self.buf.index_copy_(0, self.head, x.unsqueeze(0))

    def fill(self, mask: torch.Tensor, x: torch.Tensor) -> None:
        """Overwrite the whole history of the worlds in ``mask`` (N,) bool with their rows of ``x`` (after a reset)."""
        m = mask.reshape(1, -1, *([1] * (self.buf.dim() - 2)))
        torch.where(m, x.unsqueeze(0), self.buf, out=self.buf)  # no host sync; nothing changes for an empty mask

    def get(self, lag: torch.Tensor) -> torch.Tensor:
        """Each world's value from ``lag`` (N,) long pushes ago (clamped to the history) into ``out``; returns ``out``."""
        slot = torch.remainder(self.head - lag.clamp(0, self.history - 1), self.history)
        self.out.copy_(self.buf[slot, self._rows])
        return self.out


def substep_action_lag(latency_steps: torch.Tensor, decimation: int) -> torch.Tensor:
    """Per world and physics substep j, how many policy steps old the action applied is, for a latency of
    ``latency_steps`` (N,) physics steps: physics step t = s * decimation + j applies the action of policy step
    floor((t - d) / decimation) = s - ceil((d - j) / decimation). Shape: (N, decimation), long, >= 0."""
    j = torch.arange(decimation, device=latency_steps.device)
    return torch.div(latency_steps[:, None] - j[None] + decimation - 1, decimation, rounding_mode="floor").clamp(min=0)
