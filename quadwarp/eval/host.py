"""Where an evaluation ran: the card or CPU model, the vector instructions torch's CPU kernels use, its
thread count and the versions of the packages that step the sim and the policy. Seeded rollouts repeat bit for bit
on one host and install; another CPU (other vector kernels in torch) or package version changes the last bits, and
contact-rich rollouts then diverge, so two reports agree trial by trial only where these fields agree."""

from __future__ import annotations

import platform
from importlib import metadata
from pathlib import Path

PACKAGES = ("warp-lang", "newton", "mujoco-warp", "mujoco", "torch", "torchrl", "tensordict", "numpy")


def cpu_model(cpuinfo: str | Path = "/proc/cpuinfo") -> str:
    """The CPU's model name ("AMD EPYC 9454 48-Core Processor"), from ``cpuinfo`` where it exists, else
    :func:`platform.processor` (or the machine type)."""
    try:
        for line in Path(cpuinfo).read_text().splitlines():
            key, _, value = line.partition(":")
            if key.strip() == "model name" and value.strip():
                return value.strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def package_versions(names: tuple[str, ...] = PACKAGES) -> dict[str, str | None]:
    """Installed version of each distribution in ``names`` (None where it is not installed)."""
    out: dict[str, str | None] = {}
    for name in names:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def host_info(device: str) -> dict:
    """JSON-ready description of the machine an evaluation on ``device`` ran on."""
    import torch

    from ..learn.segments import device_name

    dev = str(device)
    card = device_name(dev) if dev.startswith("cuda") else None
    return {"cpu": cpu_model(), "cpu_capability": torch.backends.cpu.get_cpu_capability(), "card": card,
            "torch_threads": torch.get_num_threads(),
            "python": platform.python_version(), "packages": package_versions()}


def host_text(host: dict | None) -> str:
    """One line for a report's header: "host AMD EPYC (AVX2, 2 torch threads), warp-lang 1.19.0, newton 1.8.0, ..."."""
    if not host:
        return "host unknown"
    where = host["card"] or f"{host['cpu']} ({host['cpu_capability']}, {host['torch_threads']} torch threads)"
    return f"host {where}, " + ", ".join(f"{k} {v}" for k, v in host["packages"].items() if v is not None)
