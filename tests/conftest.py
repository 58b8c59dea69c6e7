"""Shared fixtures: kernel tests run on every Warp device there is (cpu always, cuda:0 when present); scripts of
``experiments/`` load as modules."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest
import warp as wp

EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"

DEVICES = ["cpu"] + (["cuda:0"] if wp.is_cuda_available() else [])


@pytest.fixture(params=DEVICES)
def device(request) -> str:
    """A Warp device name; tests taking it run once per device."""
    return request.param


@pytest.fixture
def experiment():
    """``experiment("name")``: the script ``experiments/name.py`` loaded as a module (they are not a package)."""

    def load(name: str):
        spec = importlib.util.spec_from_file_location(name, EXPERIMENTS / f"{name}.py")
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return module

    return load
