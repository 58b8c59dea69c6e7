"""``quadwarp eval``: evaluate trained policies (``eval skills``: paper Tables II / III scenarios; ``eval rows``:
the training curriculum, row by row; ``eval tally``: the sums of several ``eval skills`` reports)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from .common import positive_float, positive_int


def register(sub) -> None:
    """Add ``eval`` with its ``skills``, ``rows`` and ``tally`` subcommands."""
    e = sub.add_parser("eval", help="evaluate a trained policy (eval skills: crawl / climb / leap test lanes)",
                       description="Evaluate trained policies on fixed test scenes.")
    esub = e.add_subparsers(dest="eval_command", metavar="WHAT", required=True)
    s = esub.add_parser(
        "skills", help="success rates on crawl / climb / leap / leap-stop / climb-back test lanes",
        description="Run a policy on fixed, seeded test lanes no training run saw: a block of height 0.25-0.50 m "
                    "(climb, climb-back), a gap of width 0.20-0.50 m (leap, leap-stop), an overhang with clearance "
                    "0.35-0.18 m (crawl). One robot per trial world, all trials at once; scripted commands "
                    "(forward along the lane; leap-stop: stand 1 s at the gap edge; climb-back: walk back after "
                    "crossing). Success = base beyond the obstacle's far side without a terminating contact or fall "
                    "within the time limit. Prints JSON; writes skills.json, skills.md and skills.png to --out; "
                    "skills.md also splits each parameter's success rate by the trials' domain-randomization draws "
                    "(friction, base mass, motor strength, latencies, offsets: which draws the failures share) "
                    "and gives the failed trials' median state at their last step (base x from the obstacle, "
                    "height, pitch, front-most and highest foot) and, at the obstacle, the joints whose action sat at "
                    "the clip or whose torque sat at the limit.")
    s.add_argument("path", metavar="RUN_OR_CHECKPOINT", help="a run folder of quadwarp train (its latest.pt) or a .pt")
    s.add_argument("overrides", nargs="*", metavar="KEY=VALUE", help="config overrides by dotted path (env.*, ppo.*)")
    s.add_argument("--config", default=None, metavar="YAML",
                   help="the env config the policy trained in, where no config.yaml lies beside the checkpoint or "
                        "in its run folder (default: that config.yaml)")
    s.add_argument("--skill", default="all", choices=["crawl", "climb", "leap", "leap-stop", "climb-back", "all"],
                   help="scenario (default: all)")
    s.add_argument("--trials", type=positive_int, default=10, help="worlds per skill and parameter (default: 10)")
    s.add_argument("--params", type=positive_float, nargs="+", default=None, metavar="M",
                   help="parameter values [m] instead of each skill's default sweep (height, width or clearance); "
                        "the trials' draws follow the lane list, so compare runs with the same --params")
    s.add_argument("--speed", type=positive_float, default=0.9, help="forward command [m/s] (default: 0.9)")
    s.add_argument("--time-limit", type=positive_float, default=10.0, metavar="S",
                   help="seconds to cross (leap-stop +1 s, climb-back +3 s) (default: 10)")
    s.add_argument("--seed", type=int, default=0, help="seed of the scene noise, spawns and randomization")
    s.add_argument("--no-domain-rand", action="store_true", help="nominal robot (Table I randomization off)")
    s.add_argument("--contacts-allowed", action="store_true",
                   help="diagnosis, not the protocol: no contact ends a trial (falls, tilts and the time limit "
                        "still do), to tell a miss of the trunk's clearance from a miss of the skill")
    s.add_argument("--block-boxes", action="store_true",
                   help="each climb block a box in the physics (vertical faces, as a real block), not height-field "
                        "samples (whose face rises across one 5 cm sample, and which MuJoCo Warp collides the legs "
                        "with too deep: experiments/hfield_step_contacts.py); the climb mark is judged with it")
    s.add_argument("--resolution", type=positive_float, default=None, metavar="M",
                   help="diagnosis, not the protocol: the test scene's height-field sample [m] (default: 0.05; a "
                        "block's face rises across one sample)")
    s.add_argument("--sample-actions", action="store_true",
                   help="diagnosis, not the protocol: each action drawn from the policy's Gaussian (seeded), as in "
                        "training, not its mean: how the skill fares under the training-time noise")
    s.add_argument("--action-std", type=positive_float, default=None, metavar="S",
                   help="with --sample-actions: the Gaussian's std for every action instead of the policy's own "
                        "(how the skill fares under less or more noise)")
    s.add_argument("--device", default=None, help="cpu, cuda or cuda:N (default: cuda:0 if present, else cpu)")
    s.add_argument("--out", default=None, metavar="DIR",
                   help="report folder (default: <run>/eval_skills, or next to the checkpoint)")
    s.add_argument("--record", default=None, metavar="FILE.npz",
                   help="also write the rollout as a recording for quadwarp view (first 64 worlds)")
    s.set_defaults(run=run_skills)
    r = esub.add_parser(
        "rows", help="how far a policy gets on each row of its training curriculum, and why its runs end",
        description="Put robots on every row of the run's own curriculum terrain (its config), walk them straight "
                    "ahead at --speed, and report per row how many passed half a tile (what the curriculum "
                    "promotes for), how many stopped short without terminating, and the termination causes of the "
                    "rest (contact group, tilted, base low), and the curriculum's row change at the end "
                    "(--commands train: the training commands instead, for one episode, the passes split by the "
                    "sign of each robot's first forward command; --commands backward: straight backwards at "
                    "--speed, a backward climb of each row's height). Prints JSON; writes rows.json, rows.md and "
                    "rows.png.")
    r.add_argument("path", metavar="RUN_OR_CHECKPOINT", help="a run folder of quadwarp train (its latest.pt) or a .pt")
    r.add_argument("overrides", nargs="*", metavar="KEY=VALUE", help="config overrides by dotted path (env.*, ppo.*)")
    r.add_argument("--config", default=None, metavar="YAML",
                   help="the env of this experiment config instead of the run's (e.g. a walking policy on leap.yaml)")
    r.add_argument("--per-row", type=positive_int, default=4, help="robots on each row (default: 4)")
    r.add_argument("--speed", type=positive_float, default=0.9,
                   help="forward (--commands backward: backward) command [m/s] (default: 0.9)")
    r.add_argument("--time", type=positive_float, default=None, metavar="S",
                   help="seconds to walk (default: 8; one episode with --commands train)")
    r.add_argument("--commands", choices=("straight", "backward", "train"), default="straight",
                   help="straight: --speed straight ahead, deterministic actions (default); backward: the same "
                        "straight backwards, into the walls behind the start (Climb-Back's backward climb); train: "
                        "the env's own commands and sampled actions for one episode, as training gives them, to "
                        "see where the curriculum moves each row (its up / stay / down column) and how the robots "
                        "first commanded backwards fare (passed by first command)")
    r.add_argument("--seed", type=int, default=0, help="seed of the spawns, the randomization and the sampled actions")
    r.add_argument("--domain-rand", action="store_true", help="Table I randomization on (default: nominal robot)")
    r.add_argument("--device", default=None, help="cpu, cuda or cuda:N (default: cuda:0 if present, else cpu)")
    r.add_argument("--out", default=None, metavar="DIR",
                   help="report folder (default: <run>/eval_rows, or next to the checkpoint)")
    r.set_defaults(run=run_rows)
    t = esub.add_parser(
        "tally", help="sum eval skills reports per policy, test and parameter (over lane lists and seeds)",
        description="Sum the successes and trials of eval skills reports (skills.json) per policy (its iteration), "
                    "skill, test (the protocol, or the diagnoses a report was made with: --block-boxes, ...) and "
                    "parameter, each report once, with the rate's 95 % interval: what a keep decision compares. "
                    "Prints JSON.")
    t.add_argument("reports", nargs="+", metavar="REPORT", help="report folders of eval skills --out (or skills.json)")
    t.add_argument("--param", type=float, default=None, help="only this parameter (e.g. 0.45)")
    t.add_argument("--md", default=None, metavar="FILE", help="also write the table as Markdown")
    t.set_defaults(run=run_tally)


def _report_dir(args: argparse.Namespace, ckpt: Path, name: str) -> Path:
    """--out, else ``name`` inside the run folder given, or next to the checkpoint file."""
    return Path(args.out) if args.out else (Path(args.path) if Path(args.path).is_dir() else ckpt.parent) / name


def run_skills(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Evaluate, print the JSON, write the report."""
    from ..eval.skills import evaluate_skills, resolve_checkpoint, skill_list, write_report

    if args.action_std is not None and not args.sample_actions:
        parser.error("--action-std needs --sample-actions")
    skills = skill_list(args.skill)
    ckpt, cfg = resolve_checkpoint(args.path, args.config)
    params = {s: list(args.params) for s in skills} if args.params else None
    result = evaluate_skills(ckpt, skills, args.trials, args.device, args.seed, args.speed, args.time_limit,
                             params, not args.no_domain_rand, args.overrides, args.record,
                             contacts_fail=not args.contacts_allowed, block_boxes=args.block_boxes,
                             resolution=args.resolution, sample_actions=args.sample_actions,
                             action_std=args.action_std, config=cfg)
    result["report"] = {k: str(v) for k, v in write_report(result, _report_dir(args, ckpt, "eval_skills")).items()}
    print(json.dumps(result))
    return 0


def run_tally(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Sum the reports, print the JSON, write the Markdown where asked."""
    from ..eval.tally import table, tally

    rows = tally(args.reports, args.param)
    if args.md:
        Path(args.md).write_text(table(rows))
    print(json.dumps(rows))
    return 0


def run_rows(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Probe the curriculum rows, print the JSON, write the report."""
    from ..eval.rows import evaluate_rows, write_rows_report
    from ..eval.skills import resolve_checkpoint

    ckpt, _ = resolve_checkpoint(args.path, args.config)
    result = evaluate_rows(ckpt, args.per_row, args.device, args.seed, args.speed, args.time, args.domain_rand,
                           args.overrides, args.config, args.commands)
    result["report"] = {k: str(v) for k, v in write_rows_report(result, _report_dir(args, ckpt, "eval_rows")).items()}
    print(json.dumps(result))
    return 0
