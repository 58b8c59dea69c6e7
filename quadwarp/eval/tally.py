"""Sum ``quadwarp eval skills`` reports over lane lists and seeds: per policy (the iteration its checkpoint was saved
at), skill, test and parameter, the successes and trials of every ``skills.json`` given. A keep decision compares
these sums (at a mark, one policy's 100 trials differ by 5-10 between lane lists), so a command makes them:

    quadwarp eval tally experiments/results/skills_cpu_2026-12-24g/climb_*/ --param 0.45 [--md tally.md]

The test is "protocol", or the diagnoses a report was made with (``block_boxes``, ``contacts_allowed``,
``sample_actions[_std<s>]``, ``resolution_<m>``, ``overrides``), joined with "+": sums never mix a diagnosis into the
protocol. Prints JSON.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

from .skills import RESOLUTION_M, wilson_interval

Key = tuple[str, str, str, float]
"""(policy, skill, test, parameter); the policy is its iteration, or its checkpoint's path in a report that names
no iteration (made before 2026-12-24f)"""


def test_of(report: dict) -> str:
    """The test of ``report`` (a ``skills.json``): "protocol", or its diagnoses joined with "+"."""
    flags = (["block_boxes"] if report.get("block_boxes") else []) + \
        ([] if report.get("contacts_fail", True) else ["contacts_allowed"]) + \
        ([f"sample_actions{_std(report.get('action_std'))}"] if report.get("sample_actions") else [])
    res = report.get("resolution_m", RESOLUTION_M)
    flags += [] if abs(res - RESOLUTION_M) < 1e-9 else [f"resolution_{res:g}"]
    flags += ["overrides"] if report.get("overrides") else []
    return "+".join(flags) or "protocol"


def _std(std: float | None) -> str:
    return "" if std is None else f"_std{std:g}"


def report_files(paths: list[str | Path]) -> list[Path]:
    """The ``skills.json`` of each path (a report folder, or the file itself), in the order given, each once (a
    report named twice, by two globs, counts once)."""
    files: dict[Path, Path] = {}
    for p in map(Path, paths):
        f = p / "skills.json" if p.is_dir() else p
        if not f.is_file():
            raise FileNotFoundError(f"{p}: no skills.json (a folder `quadwarp eval skills --out` wrote)")
        files.setdefault(f.resolve(), f)
    return list(files.values())


def tally(paths: list[str | Path], param: float | None = None) -> list[dict[str, Any]]:
    """One row per (policy, skill, test, parameter) over the reports in ``paths`` (only ``param`` where given):
    successes and trials summed, the rate with its 95 % interval, how many reports and seeds went in."""
    sums: dict[Key, dict[str, Any]] = {}
    for f in report_files(paths):
        try:
            report = json.loads(f.read_text())
        except json.JSONDecodeError as err:
            raise ValueError(f"{f}: not JSON ({err})") from None
        if not isinstance(report, dict) or not isinstance(report.get("skills"), dict):
            raise ValueError(f"{f}: not a report of `quadwarp eval skills` (no \"skills\")")
        try:
            _add(sums, report, param)
        except (KeyError, TypeError, AttributeError) as err:
            raise ValueError(f"{f}: a malformed report of `quadwarp eval skills` ({err!r})") from None
    out = []

    def order(kv: tuple[Key, dict]) -> tuple:
        (policy, skill, test, p), row = kv
        return skill, test, p, row["iteration"] is not None, row["iteration"] or 0, policy

    for (policy, skill, test, p), row in sorted(sums.items(), key=order):
        lo, hi = wilson_interval(row["successes"], row["trials"])
        n = row["trials"]
        out.append({"policy": policy, "iteration": row["iteration"], "skill": skill, "test": test, "param": p,
                    "successes": row["successes"], "trials": n, "rate": round(row["successes"] / n, 3) if n else None,
                    "ci95": [round(lo, 3), round(hi, 3)], "reports": row["reports"], "seeds": sorted(row["seeds"])})
    return out


def _add(sums: dict[Key, dict[str, Any]], report: dict, param: float | None) -> None:
    """Add one report's results (only ``param`` where given) into ``sums``."""
    it, test = report.get("iteration"), test_of(report)
    policy = str(report.get("checkpoint")) if it is None else str(it)
    for skill, entry in report["skills"].items():
        for r in entry["results"]:
            if param is not None and abs(float(r["param"]) - param) > 1e-9:
                continue
            row = sums.setdefault((policy, skill, test, float(r["param"])),
                                  {"iteration": it, "successes": 0, "trials": 0, "reports": 0, "seeds": set()})
            row["successes"] += int(r["successes"])
            row["trials"] += int(r["trials"])
            row["reports"] += 1
            row["seeds"].add(int(report.get("seed", 0)))


def table(rows: list[dict[str, Any]]) -> str:
    """Markdown: one line per row of :func:`tally`."""
    lines = ["| policy | skill | test | param | successes | rate | 95 % interval | reports | seeds |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        rate = "-" if r["rate"] is None else f"{r['rate']:.2f}"
        lines.append(f"| {r['policy']} | {r['skill']} | {r['test']} | "
                     f"{r['param']:.2f} | {r['successes']}/{r['trials']} | {rate} | "
                     f"{r['ci95'][0]:.2f}-{r['ci95'][1]:.2f} | {r['reports']} | "
                     f"{', '.join(map(str, r['seeds']))} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    """``python -m quadwarp.eval.tally ...``: ``quadwarp eval tally ...``."""
    from ..cli import main as cli

    return cli(["eval", "tally", *(sys.argv[1:] if argv is None else argv)])


if __name__ == "__main__":
    sys.exit(main())
