"""The PPO update as one CUDA graph: every epoch's minibatch steps (gather, ClipPPOLoss forward, backward, gradient
clip, fused Adam, KL-adaptive learning rate) captured once and replayed every iteration.

Eager, those steps took about 19 ms a minibatch at 4096 robots on an H100, 0.385 s of a 0.715 s training iteration
(``quadwarp bench env``), for small networks on 24,576 samples: host-bound, launching hundreds of small kernels a
step (and, then, waiting on three host syncs a minibatch, since removed). A replay launches them all at once. The
graph reads the rollout and the epochs' permutations from static buffers that each update refills, and writes its
statistics to a static vector.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import torch
from tensordict import TensorDictBase

if TYPE_CHECKING:
    from .ppo import PPOTrainer


class GraphUnsafe(RuntimeError):
    """The minibatch steps synchronise with the host, so they cannot be captured; found before capturing, so eager
    updates still work."""


class UpdateGraph:
    """``trainer._epochs`` captured for rollouts shaped like ``flat`` and permutations shaped like ``perms``.

    Capture needs warm-up steps (cuDNN autotuning, the optimizer's lazily made state); they run on a copy of the
    data and are then undone, so the networks, the optimizer state and the learning rate are what they were before:
    the first replay makes the first update. Raises ``GraphUnsafe`` if the warm-up finds a host sync (nothing was
    captured: the trainer goes on eagerly), ``RuntimeError`` if the capture itself fails.
    """

    def __init__(self, trainer: "PPOTrainer", flat: TensorDictBase, perms: torch.Tensor, warmup_epochs: int = 1):
        self.trainer = trainer
        device = trainer.device
        self.flat = flat.clone()
        """Static rollout (flattened, without "next"): each replay reads it."""
        self.perms = perms.clone()
        """Static permutations, one row per epoch."""
        saved = snapshot(trainer)
        side = torch.cuda.Stream(device)
        side.wait_stream(torch.cuda.current_stream(device))
        try:
            # a host sync in the steps would break the capture, and a failed capture leaves torch's CUDA generator
            # unusable: the warm-up runs in "error" sync-debug mode, so such a step fails here, before capturing
            mode = torch.cuda.get_sync_debug_mode()
            torch.cuda.set_sync_debug_mode("error")
            try:
                with torch.cuda.stream(side):
                    trainer._epochs(self.flat, self.perms[:warmup_epochs])
            except RuntimeError as err:
                raise GraphUnsafe(f"the minibatch steps sync the host: {err}") from err
            finally:
                torch.cuda.set_sync_debug_mode(mode)
            torch.cuda.current_stream(device).wait_stream(side)
            self.graph = torch.cuda.CUDAGraph()
            try:
                with torch.cuda.graph(self.graph):
                    self.sums = trainer._epochs(self.flat, self.perms)
                    """Static statistics sums the replay writes."""
            except RuntimeError as err:
                raise RuntimeError(
                    f"CUDA graph capture of the PPO update failed ({err}). A failed capture leaves torch's CUDA "
                    "random generator unusable, so this process cannot go on with eager updates: run again with "
                    "ppo.cuda_graph=false") from err
        finally:
            try:  # the warm-up's side stream included
                torch.cuda.synchronize(device)
            except RuntimeError:  # after a failed capture, the capture's error is the one to report
                pass
            restore(trainer, saved)

    def fits(self, flat: TensorDictBase) -> bool:
        """Whether ``flat`` has the captured batch size and keys."""
        return flat.batch_size == self.flat.batch_size and set(flat.keys(True, True)) == set(
            self.flat.keys(True, True))

    def replay(self, flat: TensorDictBase, perms: torch.Tensor) -> torch.Tensor:
        """Run the captured update on ``flat`` with ``perms``; returns the (static) statistics sums."""
        self.flat.update_(flat)
        self.perms.copy_(perms)
        self.graph.replay()
        return self.sums


# --- undoing the warm-up ---------------------------------------------------------------------------


def snapshot(trainer: "PPOTrainer") -> dict:
    """Copies of the trainer's network tensors, optimizer state and learning rate, for ``restore``."""
    opt = {id(p): {k: v.clone() for k, v in st.items() if torch.is_tensor(v)}
           for p, st in trainer.optimizer.state.items()}
    return {"model": {k: v.clone() for k, v in trainer.model.state_dict().items()}, "opt": opt,
            "lr": trainer._lr.clone()}


@torch.no_grad()
def restore(trainer: "PPOTrainer", saved: dict) -> None:
    """Put back what ``snapshot`` saved, in place (a captured graph keeps pointers to these tensors); optimizer state
    made since (Adam's moments and step count, made lazily by the first step) is zeroed, which Adam treats as fresh;
    gradients are zeroed."""
    for k, v in trainer.model.state_dict().items():
        v.copy_(saved["model"][k])
    trainer._lr.copy_(saved["lr"])
    for p, st in trainer.optimizer.state.items():
        before = saved["opt"].get(id(p), {})
        for k, v in st.items():
            if torch.is_tensor(v):
                v.copy_(before[k]) if k in before else v.zero_()
    for p in trainer.model.parameters():
        if p.grad is not None:
            p.grad.zero_()
