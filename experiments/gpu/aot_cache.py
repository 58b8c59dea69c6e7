"""Build the GPU machine's Warp kernel cache on this CPU-only machine, for when `.gpu/warp-cache.tar.xz` is lost.

    python experiments/gpu/aot_cache.py [--skills climb crawl leap] [--arch 90] [--out .gpu/warp-cache.tar.xz]

One training iteration of each skill on the CPU (4 envs, from its kept policy) loads every Warp module that the
training uses; each loaded module is then compiled ahead of time (`wp.compile_aot_module`) for sm_ARCH, as PTX and
as CUBIN (which one the GPU machine loads depends on its driver), into Warp's kernel cache, and the cache is packed
as the tar that `stage.sh` restores. Warp names a cached module by a hash of its code and its options for the
target (the CPU's, with one thread a block, hash differently: its own cache folders stay beside these), not of the
card, so the GPU run finds them; kernels launched there with a block size of their own (mujoco_warp's tile
kernels) compile there as before. Measured 2026-12-22: 63 modules, 464 s
on this machine's 2 cores (NVRTC), 9.4 MB packed; on an NVIDIA H100 80GB HBM3 a climb run then loaded 52 of its 64
modules from this cache and compiled 12 (27 s), and its first iteration came 44 s after the start
(`experiments/results/aot_cache_2026-12-22b/`).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def load_modules(skills: list[str], run_root: str) -> None:
    """One CPU training iteration of each skill: every module its env and trainer launch gets loaded."""
    from quadwarp.cli import main

    for skill in skills:
        init = ROOT / "checkpoints" / skill / "policy.pt"
        if not init.is_file():
            raise SystemExit(f"aot_cache: no kept policy for {skill!r}: {init}")
        print(f"[aot_cache] loading the modules of {skill} (one CPU iteration)", flush=True)
        rc = main(["train", str(ROOT / "configs" / "locomotion" / f"{skill}.yaml"), "--num-envs", "4",
                   "--device", "cpu", "--time-budget", "1", f"ppo.run_root={run_root}", f"ppo.init_from={init}"])
        if rc:
            raise SystemExit(f"aot_cache: the CPU iteration of {skill} failed (exit status {rc})")


def loaded_modules() -> list:
    """The Warp modules loaded on some device in this process."""
    from warp._src.context import user_modules

    return [m for m in user_modules.values() if m.execs]


def compile_modules(modules: list, arch: int, module_dir: str | None = None) -> dict:
    """Compile ``modules`` for sm_``arch``, PTX and CUBIN, into Warp's kernel cache (or ``module_dir``)."""
    import warp as wp

    started, failed = time.time(), []
    for i, module in enumerate(modules, 1):
        for use_ptx in (True, False):
            try:
                wp.compile_aot_module(module, arch=arch, module_dir=module_dir, use_ptx=use_ptx)
            except Exception as err:  # noqa: BLE001 - one module that will not compile must not stop the rest
                failed.append(f"{module.name} ({'ptx' if use_ptx else 'cubin'}): {type(err).__name__}: {err}")
        print(f"[aot_cache] {i}/{len(modules)} modules, {time.time() - started:.0f} s: {module.name}", flush=True)
    return {"modules": len(modules), "failed": failed, "compile_s": round(time.time() - started, 1),
            "cache_dir": module_dir or wp.config.kernel_cache_dir}


def pack(cache_root: Path, out: Path) -> None:
    """The whole cache (Warp's version folders) as an xz tar, written atomically."""
    from quadwarp.fileio import atomic_write

    with atomic_write(out) as f:
        tar = subprocess.Popen(["tar", "-C", str(cache_root), "-cf", "-", "."], stdout=subprocess.PIPE)
        subprocess.run(["xz", "-3", "-T2"], stdin=tar.stdout, stdout=f, check=True)
        tar.stdout.close()
        if tar.wait():
            raise SystemExit(f"aot_cache: tar of {cache_root} failed")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--skills", nargs="+", default=["climb", "crawl", "leap"])
    p.add_argument("--arch", type=int, default=90, help="CUDA compute capability (90: H100 and H200)")
    p.add_argument("--out", type=Path, default=ROOT / ".gpu" / "warp-cache.tar.xz")
    args = p.parse_args(argv)
    with tempfile.TemporaryDirectory() as runs:
        load_modules(args.skills, runs)
    summary = compile_modules(loaded_modules(), args.arch)
    cache_root = Path(summary["cache_dir"]).parent  # ~/.cache/warp, holding the 1.19.0 folder: as stage.sh unpacks
    pack(cache_root, args.out)
    summary |= {"arch": args.arch, "out": str(args.out), "out_bytes": args.out.stat().st_size}
    print(json.dumps(summary, indent=1))
    return 1 if summary["failed"] else 0


if __name__ == "__main__":
    sys.exit(main())
