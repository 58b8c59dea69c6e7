"""Join two runs of experiments/compare_rsl_rl.py made apart (one ``--learners ours``, one ``--learners rsl_rl``,
e.g. at once on one GPU by experiments/gpu/side_by_side.sh) into one comparison folder.

    python experiments/join_compare.py OURS_DIR RSL_RL_DIR --out DIR

Each DIR is a ``compare_rsl_rl.py --out`` folder. The two must have run the same config, env (toy or Newton),
robots, env-steps and device, and rsl_rl's run must have had the hyperparameters that ours' settings give rsl_rl
(an override only ours got, such as ``ppo.timeout_bootstrap=next``, may differ; one that changes a shared
hyperparameter is an error naming it). ``DIR`` gets both learners' folders (curve, evaluation, runtime) and
``compare_rsl_rl.py --learners ""`` writes the joint summary and plot there with ours' overrides.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import compare_rsl_rl  # noqa: E402
from quadwarp.fileio import finite_or_none  # noqa: E402

SAME = ("env", "config", "num_envs", "env_steps_per_learner", "device")
"""Summary keys both runs must share."""


def _summary(run_dir: Path, learner: str) -> dict:
    path = run_dir / "summary.json"
    if not path.is_file():
        raise SystemExit(f"join_compare: no summary.json in {run_dir} (a compare_rsl_rl.py --out folder?)")
    summary = json.loads(path.read_text())
    if not (run_dir / learner / "curve.csv").is_file():
        raise SystemExit(f"join_compare: {run_dir} has no {learner}/curve.csv (was it run with --learners {learner}?)")
    return summary


def _differences(a, b, prefix: str = "") -> list[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        return [d for k in sorted(set(a) | set(b)) for d in _differences(a.get(k), b.get(k), f"{prefix}{k}.")]
    return [] if a == b else [f"{prefix.rstrip('.')}: {a!r} vs {b!r}"]


def join(ours_dir: Path, rsl_rl_dir: Path, out: Path) -> dict:
    ours, theirs = _summary(ours_dir, "ours"), _summary(rsl_rl_dir, "rsl_rl")
    for key in SAME:
        if ours.get(key) != theirs.get(key):
            raise SystemExit(f"join_compare: the runs differ in {key}: {ours.get(key)!r} (ours) vs "
                             f"{theirs.get(key)!r} (rsl_rl)")
    cfg = compare_rsl_rl.resolve(ours["config"], ours.get("overrides", []), ours["num_envs"], ours["device"])
    expected = json.loads(json.dumps(finite_or_none(compare_rsl_rl.rsl_rl_train_cfg(cfg.ppo))))
    diff = _differences(expected, theirs["hyperparameters"]["rsl_rl"])
    if diff:
        raise SystemExit("join_compare: rsl_rl's run had other hyperparameters than ours' settings give it: "
                         + "; ".join(diff[:5]))
    out.mkdir(parents=True, exist_ok=True)
    for src, name in ((ours_dir, "ours"), (rsl_rl_dir, "rsl_rl")):
        if (out / name).resolve() != (src / name).resolve():
            shutil.rmtree(out / name, ignore_errors=True)
            shutil.copytree(src / name, out / name, ignore=shutil.ignore_patterns("run"))  # no checkpoints
    given = list(ours.get("overrides", []))
    if given[:len(compare_rsl_rl.SCRIPT_OVERRIDES)] == list(compare_rsl_rl.SCRIPT_OVERRIDES):
        given = given[len(compare_rsl_rl.SCRIPT_OVERRIDES):]  # the script sets those again
    argv = ["--config", ours["config"], "--env-steps", str(ours["env_steps_per_learner"]), "--num-envs",
            str(ours["num_envs"]), "--device", ours["device"], "--learners", "", "--out", str(out),
            *(["--toy"] if ours["env"] == "toy" else []), *given]
    return compare_rsl_rl.main(argv)


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("ours_dir", type=Path, help="compare_rsl_rl.py --out folder of the run with --learners ours")
    ap.add_argument("rsl_rl_dir", type=Path, help="the same for --learners rsl_rl")
    ap.add_argument("--out", type=Path, required=True, help="the joint folder (may be one of the two)")
    args = ap.parse_args(argv)
    return join(args.ours_dir, args.rsl_rl_dir, args.out)


if __name__ == "__main__":
    main(sys.argv[1:])
