"""Keep a run in the repository: its small ``policy.pt`` and its whole history, across GPU machines and sessions.

A GPU run lives on a machine that is given back, and its folder at home (``.gpu/resume/``, ignored) is lost with the
checkout; a kept folder (``checkpoints/<skill>/``) is committed. It holds ``policy.pt`` (the networks and
normalizers and the curriculum rows, ~2 MB; a later run starts from it with ``ppo.init_from``, continuing its
iteration and env-step counts and its curriculum), ``config.yaml`` of the latest run, and ``metrics.csv`` /
``segments.jsonl`` of every run kept into it, so the learning curve and the training time per card
(``segments.training_summary``) cover the whole history.

    python -m quadwarp.learn.keep .gpu/resume/leap/20261214-031500 checkpoints/leap
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import sys
from pathlib import Path

import torch

from ..fileio import write_bytes_atomic
from .checkpoint import POLICY_KEYS, mean_row, saved_curriculum
from .segments import FILE as SEGMENTS


def _rows(path: Path) -> tuple[list[str], list[dict[str, str]]]:
    if not path.is_file():
        return [], []
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        return list(reader.fieldnames or []), list(reader)


def merge_metrics(old: Path, new: Path) -> bytes:
    """``old``'s rows before ``new``'s first iteration, then ``new``'s rows, over the union of both columns (a
    resumed or re-initialized run rewrites the iterations it repeats)."""
    old_cols, old_rows = _rows(old)
    new_cols, new_rows = _rows(new)
    if not new_rows:
        raise ValueError(f"{new}: no metrics rows to keep")
    first = int(float(new_rows[0]["iteration"]))
    cols = new_cols + [c for c in old_cols if c not in new_cols]
    rows = [r for r in old_rows if int(float(r["iteration"])) < first] + new_rows
    out = io.StringIO()
    writer = csv.DictWriter(out, fieldnames=cols, restval="", lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return out.getvalue().encode()


def merge_segments(old: Path, new: Path) -> bytes:
    """The segment lines of both files, each once, in order of their start."""
    lines: dict[str, dict] = {}
    for path in (old, new):
        if path.is_file():
            for text in path.read_text().splitlines():
                if text.strip():
                    seg = json.loads(text)
                    lines[json.dumps(seg, sort_keys=True)] = seg
    ordered = sorted(lines.values(), key=lambda s: (s.get("started", ""), s.get("from_iteration", 0)))
    return "".join(json.dumps(s) + "\n" for s in ordered).encode()


def _policy_file(run: Path) -> Path:
    for candidate in (run / "checkpoints" / "policy.pt", run / "policy.pt"):
        if candidate.is_file():
            return candidate
    raise FileNotFoundError(f"{run}: no checkpoints/policy.pt (is it a run folder?)")


def keep_run(run: str | Path, dest: str | Path, policy: str | Path | None = None) -> dict:
    """Copy ``run``'s policy (or ``policy``: one of its snapshots, :mod:`.snapshots`) and config into ``dest`` and
    merge its metrics and segments into ``dest``'s; every file is replaced atomically. Returns what ``dest`` holds
    now. A snapshot's run goes on past it: its later rows stay in the history until a run started from the kept
    policy rewrites those iterations (:func:`merge_metrics`)."""
    run, dest = Path(run), Path(dest)
    src = _policy_file(run) if policy is None else Path(policy)
    if not src.is_file():
        raise FileNotFoundError(f"--policy: no file at {src}")
    ckpt = torch.load(src, map_location="cpu", weights_only=True)
    missing = [k for k in POLICY_KEYS if k not in ckpt]
    if missing:
        raise ValueError(f"{src}: not a policy checkpoint (no {' / '.join(missing)})")
    data = src.read_bytes()
    latest = src.parent / "latest.pt"
    if ckpt.get("curriculum") is None and latest.is_file():
        # policy.pt of a trainer from before it kept the curriculum rows: they are in the run's full checkpoint
        curriculum = saved_curriculum(torch.load(latest, map_location="cpu", weights_only=True))
        if curriculum is not None:
            ckpt["curriculum"] = curriculum
            buf = io.BytesIO()
            torch.save(ckpt, buf)
            data = buf.getvalue()
    dest.mkdir(parents=True, exist_ok=True)
    metrics = merge_metrics(dest / "metrics.csv", run / "metrics.csv")
    segments = merge_segments(dest / SEGMENTS, run / SEGMENTS)
    write_bytes_atomic(dest / "policy.pt", data)
    if (run / "config.yaml").is_file():
        write_bytes_atomic(dest / "config.yaml", (run / "config.yaml").read_bytes())
    write_bytes_atomic(dest / "metrics.csv", metrics)
    write_bytes_atomic(dest / SEGMENTS, segments)
    cur = ckpt.get("curriculum")
    return {"dest": str(dest), "iteration": int(ckpt["iteration"]), "env_steps": int(ckpt["total_env_steps"]),
            "metrics_rows": metrics.count(b"\n") - 1, "segments": segments.count(b"\n"),
            "curriculum_mean_row": None if cur is None else round(mean_row(cur), 2)}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m quadwarp.learn.keep", description=__doc__.splitlines()[0])
    p.add_argument("run", help="run folder (checkpoints/policy.pt, metrics.csv, segments.jsonl, config.yaml)")
    p.add_argument("dest", help="kept folder, e.g. checkpoints/leap")
    p.add_argument("--policy", help="keep this snapshot of the run (RUN/snapshots/policy_<it>.pt) instead of its "
                                    "checkpoints/policy.pt")
    args = p.parse_args(argv)
    try:
        print(json.dumps(keep_run(args.run, args.dest, args.policy)))
    except (FileNotFoundError, ValueError) as err:
        print(f"keep: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
