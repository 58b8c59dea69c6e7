"""Seeds together: several runs of experiments/compare_rsl_rl.py (one seed each) summed up per learner.

    python experiments/aggregate_compare.py DIR [DIR ...] [--out FILE.json] [--plot FILE.png] [--allow-differing KEY]

Each DIR holds a ``summary.json`` of compare_rsl_rl.py. The runs must be like for like: the same config, robots,
env-steps, device and hyperparameters, the seed aside (and our implementation switches ``cuda_graph``,
``fused_adam``, ``tf32``, which compute the same); a run that differs is an error naming the key, unless that key is
passed to ``--allow-differing``. Prints JSON: each run's seed and numbers, and per metric (final mean return, final
reward per step, evaluation reward per step where every run has an evaluation, env-steps/s) both learners' mean,
sample std, min and max over the runs, the mean of the per-run ratios ours / rsl_rl, and the difference of the means
with its standard error, t, degrees of freedom and two-sided p (Welch's test; p needs scipy), and the one-sided 95 %
lower confidence bound of that difference, also as a fraction of rsl_rl's mean: "ours is at most that much worse"
at 95 % (a non-inferiority reading; no finite number of seeds can show "at least as well" exactly). One run says
little: the KL-adaptive learning rate makes single runs part.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from quadwarp.fileio import atomic_write, emit_json, finite_or_none  # noqa: E402

METRICS = {
    "final_mean_return": lambda s, who: s[who]["final_mean_return"],
    "final_mean_step_reward": lambda s, who: s[who]["final_mean_step_reward"],
    "eval_mean_step_reward": lambda s, who: s["eval"][who]["mean_step_reward"],
    "mean_steps_per_s": lambda s, who: s[who]["mean_steps_per_s"],
}
"""What is aggregated, read off one summary for one learner ("ours" / "rsl_rl")."""

SAME_ANYWAY = ("ppo.seed", "env.seed", "ppo.cuda_graph", "ppo.fused_adam", "ppo.tf32", "env.cuda_graph")
"""Keys allowed to differ between runs: the seed, and switches of ours that compute the same."""


def load(run_dir: Path) -> dict:
    path = Path(run_dir) / "summary.json"
    if not path.is_file():
        raise SystemExit(f"aggregate_compare: no summary.json in {run_dir} (a compare_rsl_rl.py --out folder?)")
    try:
        summary = json.loads(path.read_text())
    except json.JSONDecodeError as err:
        raise SystemExit(f"aggregate_compare: {path} is not JSON: {err}") from err
    for who in ("ours", "rsl_rl"):
        if not isinstance(summary.get(who), dict):
            raise SystemExit(f"aggregate_compare: {path} has no '{who}' results")
    return summary


def flat_settings(summary: dict) -> dict:
    """The settings that make two runs like for like, as dotted keys."""
    out = {k: summary.get(k) for k in ("config", "num_envs", "env_steps_per_learner", "device")}

    def walk(prefix: str, obj) -> None:
        if isinstance(obj, dict):
            for k, v in obj.items():
                walk(f"{prefix}.{k}" if prefix else str(k), v)
        else:
            out[prefix] = obj

    walk("", summary.get("hyperparameters", {}))  # ppo.*, model.* (ppo.model.* on the command line), rsl_rl.*
    for override in summary.get("overrides", []):  # the env's settings are in the summary as overrides only
        key, _, value = override.partition("=")
        if key.startswith("env."):
            out[key] = value
    return out


def _canonical(key: str) -> str:
    """A settings key as ``flat_settings`` names it (``ppo.model.x`` on the command line is ``model.x`` there)."""
    return key.removeprefix("ppo.") if key.startswith("ppo.model.") else key


def check_like_for_like(summaries: list[dict], dirs: list[Path], allowed: set[str]) -> None:
    allowed = {_canonical(k) for k in allowed} | set(SAME_ANYWAY)
    ref = flat_settings(summaries[0])
    for summary, d in zip(summaries[1:], dirs[1:]):
        cur = flat_settings(summary)
        for key in sorted(set(ref) | set(cur)):
            if key not in allowed and ref.get(key) != cur.get(key):
                raise SystemExit(f"aggregate_compare: {d} differs from {dirs[0]} in {key}: {cur.get(key)!r} vs "
                                 f"{ref.get(key)!r} (pass --allow-differing {key} if that is intended)")


def seed_of(summary: dict):
    ppo = summary.get("hyperparameters", {}).get("ppo", {})
    return ppo.get("seed")


def stats(xs: list[float]) -> dict:
    n = len(xs)
    mean = sum(xs) / n
    std = math.sqrt(sum((x - mean) ** 2 for x in xs) / (n - 1)) if n > 1 else float("nan")
    return {"mean": mean, "std": std, "min": min(xs), "max": max(xs), "n": n}


def welch_df(a: dict, b: dict) -> float | None:
    """Welch-Satterthwaite degrees of freedom of the difference of two means (None without spread)."""
    va, vb = a["std"] ** 2 / a["n"], b["std"] ** 2 / b["n"]
    den = (va ** 2 / (a["n"] - 1) if va else 0.0) + (vb ** 2 / (b["n"] - 1) if vb else 0.0)
    return (va + vb) ** 2 / den if den > 0 else None


def _student_t():
    """scipy's Student's t distribution, None without scipy."""
    try:
        from scipy.stats import t as student_t
    except ImportError:
        return None
    return student_t


def two_sided_p(t: float | None, df: float | None) -> float | None:
    """P(|T| >= |t|) for Student's t with ``df`` degrees of freedom (scipy's; None without scipy or df)."""
    dist = _student_t() if t is not None and df is not None else None
    return None if dist is None else float(2.0 * dist.sf(abs(t), df))


def lower_bound_95(diff: float, se: float, df: float | None) -> float | None:
    """One-sided 95 % lower confidence bound of a difference of means (Welch; scipy's t quantile; None without)."""
    dist = _student_t() if df is not None and math.isfinite(se) else None
    return None if dist is None else float(diff - dist.ppf(0.95, df) * se)


def compare(ours: list[float], theirs: list[float]) -> dict:
    a, b = stats(ours), stats(theirs)
    ratios = [o / t for o, t in zip(ours, theirs) if t != 0]
    spread = a["n"] > 1 and b["n"] > 1
    se = math.sqrt(a["std"] ** 2 / a["n"] + b["std"] ** 2 / b["n"]) if spread else float("nan")
    diff = a["mean"] - b["mean"]
    t = diff / se if se and math.isfinite(se) else None
    df = welch_df(a, b) if spread else None
    low = lower_bound_95(diff, se, df)
    return {"ours": a, "rsl_rl": b, "mean_ratio_ours_over_rsl_rl": sum(ratios) / len(ratios) if ratios else None,
            "diff_of_means": diff, "diff_stderr": se, "t": t, "welch_df": df, "p_two_sided": two_sided_p(t, df),
            "diff_lower_95": low,
            "diff_lower_95_over_rsl_rl_mean": low / abs(b["mean"]) if low is not None and b["mean"] else None,
            "ours_mean_at_least_rsl_rl": diff >= 0}


def aggregate(dirs: list[Path], allowed: set[str] = frozenset()) -> dict:
    if not dirs:
        raise SystemExit("aggregate_compare: give at least one compare_rsl_rl.py --out folder")
    summaries = [load(d) for d in dirs]
    check_like_for_like(summaries, dirs, set(allowed))
    runs, metrics = [], {}
    for d, s in zip(dirs, summaries):
        row = {"dir": str(d), "seed": seed_of(s)}
        for name, get in METRICS.items():
            try:
                row[name] = {who: float(get(s, who)) for who in ("ours", "rsl_rl")}
            except (KeyError, TypeError):
                row[name] = None
        runs.append(row)
    for name in METRICS:
        vals = [r[name] for r in runs]
        if all(v is not None and all(math.isfinite(x) for x in v.values()) for v in vals):
            metrics[name] = compare([v["ours"] for v in vals], [v["rsl_rl"] for v in vals])
    return {"runs": runs, "seeds": [r["seed"] for r in runs], "metrics": metrics,
            "allowed_to_differ": sorted(_canonical(k) for k in allowed), "settings": flat_settings(summaries[0])}


def plot(result: dict, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(result["metrics"])
    fig, axes = plt.subplots(1, len(names), figsize=(3.2 * len(names), 3.2), squeeze=False)
    for ax, name in zip(axes[0], names):
        for i, who in enumerate(("ours", "rsl_rl")):
            xs = [r[name][who] for r in result["runs"]]
            ax.scatter([i] * len(xs), xs, color=f"C{i}", alpha=0.7)
            m = result["metrics"][name][who]
            ax.errorbar([i + 0.15], [m["mean"]], yerr=[0.0 if math.isnan(m["std"]) else m["std"]], fmt="_",
                        color=f"C{i}", markersize=14, capsize=4)
        ax.set_xticks([0, 1], ["ours", "rsl_rl"])
        ax.set_xlim(-0.5, 1.5)
        ax.set_title(name, fontsize=9)
        ax.grid(alpha=0.3)
    fig.suptitle(f"{len(result['runs'])} runs, seeds {result['seeds']} (dots: runs; bars: mean +- std)", fontsize=9)
    fig.tight_layout()
    with atomic_write(path) as f:
        fig.savefig(f, format="png", dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dirs", nargs="+", type=Path, metavar="DIR", help="compare_rsl_rl.py --out folders, one per seed")
    ap.add_argument("--out", type=Path, help="also write the JSON here")
    ap.add_argument("--plot", type=Path, help="a PNG: each metric's runs and means per learner")
    ap.add_argument("--allow-differing", action="append", default=[], metavar="KEY",
                    help="a settings key (dotted, e.g. ppo.clip_grad_per_network) allowed to differ between runs")
    args = ap.parse_args(argv)
    result = aggregate(args.dirs, set(args.allow_differing))
    emit_json(finite_or_none(result), args.out, indent=2)
    if args.plot:
        plot(result, args.plot)
    return result


if __name__ == "__main__":
    main(sys.argv[1:])
