"""The report of a run's snapshot evaluations (``experiments/gpu/eval_snapshots.sh``): every ``eval_<it>/`` folder
under ``RUN/snapshots/`` made with the same ``eval skills`` arguments (its ``args`` file), as one table, iterations
down and parameters across (``eval.md``), and a plot of each parameter's success rate against the iteration with its
95 % interval (``eval.png``): along one run the skill comes and goes, and the plot shows where.

    python -m quadwarp.eval.snapshots RUN/snapshots "ARGS"
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .skills import wilson_interval

Row = tuple[int, str, dict[float, tuple[int, int]]]
"""(iteration, skill, {parameter: (successes, trials)})"""


def collect(folder: str | Path, args: str) -> list[Row]:
    """The evaluations under ``folder`` whose ``args`` file reads ``args``, sorted by iteration and skill."""
    rows: list[Row] = []
    for f in Path(folder).glob("eval_*/skills.json"):
        a = f.parent / "args"
        if not (a.is_file() and a.read_text().strip() == args.strip()):
            continue
        it = f.parent.name.removeprefix("eval_")
        if not it.isdigit():
            raise ValueError(f"{f.parent}: an evaluation folder is named eval_<iteration>")
        for skill, res in json.loads(f.read_text())["skills"].items():
            rows.append((int(it), skill, {float(r["param"]): (int(r["successes"]), int(r["trials"]))
                                          for r in res["results"]}))
    return sorted(rows, key=lambda r: (r[0], r[1]))


def table(rows: list[Row], args: str) -> str:
    """Markdown: one line per iteration and skill, ``successes/trials`` per parameter ("-" where not run)."""
    params = sorted({p for r in rows for p in r[2]})
    lines = [f"eval skills {args}", "", "| iteration | skill | " + " | ".join(f"{p:.2f}" for p in params) + " |",
             "|" + " --- |" * (2 + len(params))]
    lines += [f"| {it} | {skill} | " + " | ".join("%d/%d" % s[p] if p in s else "-" for p in params) + " |"
              for it, skill, s in rows]
    return "\n".join(lines) + "\n"


def plot(rows: list[Row], path: str | Path, title: str = "") -> Path:
    """Success rate against iteration, a line per (skill, parameter), shaded with its Wilson 95 % interval."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    skills = sorted({r[1] for r in rows})
    fig, axes = plt.subplots(1, len(skills), figsize=(6.4 * len(skills), 4.0), squeeze=False)
    for ax, skill in zip(axes[0], skills):
        mine = [r for r in rows if r[1] == skill]
        for p in sorted({p for r in mine for p in r[2]}):
            pts = [(it, s[p]) for it, _, s in mine if p in s]
            its = [it for it, _ in pts]
            ci = [wilson_interval(k, n) for _, (k, n) in pts]
            (line,) = ax.plot(its, [k / n for _, (k, n) in pts], "o-", ms=3, label=f"{p:.2f}")
            ax.fill_between(its, [c[0] for c in ci], [c[1] for c in ci], color=line.get_color(), alpha=0.15)
        ax.set_title(f"{skill} {title}".strip())
        ax.set_xlabel("iteration")
        ax.set_ylabel("success rate")
        ax.set_ylim(-0.05, 1.05)
        ax.grid(alpha=0.3)
        ax.legend(title="param [m]", fontsize=8)
    fig.tight_layout()
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(path)
    return path


def set_title(folder: str | Path) -> str:
    """The plot title's run of a set of evaluations: ``(RUN)`` for ``RUN/snapshots``, ``(RUN, TAG)`` for a TAG set,
    ``RUN/snapshots/TAG``."""
    folder = Path(folder)
    if folder.name == "snapshots":
        return f"({folder.parent.name})"
    return f"({folder.parent.parent.name}, {folder.name})"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("folder", help="RUN/snapshots (or a TAG set in it, RUN/snapshots/TAG), holding eval_<iteration>/ "
                                   "folders")
    ap.add_argument("args", help="the eval skills arguments the evaluations were made with (their args file)")
    a = ap.parse_args(argv)
    folder = Path(a.folder)
    if not folder.is_dir():
        ap.error(f"{folder}: no such folder")
    rows = collect(folder, a.args)
    if not rows:
        print(f"eval_snapshots: no evaluation under {folder} made with: {a.args}", file=sys.stderr)
        return 1
    text = table(rows, a.args)
    tmp = folder / "eval.md.tmp"
    tmp.write_text(text)
    tmp.replace(folder / "eval.md")
    plot(rows, folder / "eval.png", title=set_title(folder))
    print(text, end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
