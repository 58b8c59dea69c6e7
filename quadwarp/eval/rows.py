"""``quadwarp eval rows``: how far a policy gets on each row of its training curriculum, and why its runs end.

The probe builds the run's own env (its config: terrain kinds, rows, terminations) with ``per_row`` robots on every
curriculum row, walks them straight ahead at a fixed speed and heading, and records per robot the furthest distance
from its spawn (``mean_advance_m``: where its trial ended, along its spawn's facing) and the first termination with
its cause (the env's ``termination_causes``, or "diverged" for a world whose physics ran away). A robot that gets
past half a tile has done what the curriculum promotes for; one that neither gets there nor terminates stopped. This
is the question a stalled terrain level asks: does the policy fail at a row (and how), or stop in front of it?

With ``commands="train"`` the robots get the env's own commands (sampled and resampled as in training) and sampled
actions instead, for one episode, and each row also reports the curriculum's decision at the end of that episode
(``curriculum_move``: up, stay or down): whether training's commands, not the terrain, hold the mean row below the
rows that a straight walk passes; each row then splits its passes by the sign of each robot's first forward
command (``by_command``: forward, backward, none), so a row whose backward-commanded robots never cross shows that
the policy climbs out of the tile only facing the wall. ``commands="backward"`` walks every robot straight
backwards at ``speed`` instead (deterministic actions): the start's walls, all round it on the climb tiles, then lie
behind it, so each row asks for a backward climb (Climb-Back's second half) of that row's height.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from ..terrain.curriculum import row_obstacle_range
from .host import host_info, host_text


def track_step(reach: torch.Tensor, ended: torch.Tensor, dist: torch.Tensor, terminated: torch.Tensor,
               diverged: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """One step of the probe, all (N,): the furthest distance of the robots still on their trial, and which of them
    terminate and which diverge now. A diverged world's position (runaway physics) is no move: it ends the trial
    without counting, as a termination does."""
    diverged = diverged & ~ended
    reach = torch.where(ended | diverged, reach, torch.maximum(reach, dist))
    return reach, terminated & ~ended & ~diverged, diverged


COMMANDS = ("straight", "backward", "train")


def pass_counts(passed: np.ndarray, groups: dict[str, np.ndarray]) -> dict[str, dict[str, int]]:
    """Passes and robots of each group (a bool mask over ``passed``), the groups with robots only."""
    return {name: {"passed": int(passed[w].sum()), "trials": int(w.sum())} for name, w in groups.items() if w.any()}


def passes_text(counts: dict[str, dict[str, int]]) -> str:
    """``name passed/trials, ...`` of :func:`pass_counts`."""
    return ", ".join(f"{k} {v['passed']}/{v['trials']}" for k, v in counts.items())


def command_split(passed: np.ndarray, first_vx: np.ndarray) -> dict[str, dict[str, int]]:
    """Passes and robots per sign of each robot's first forward command (m/s; 0 below ``min_lin_vel``), the
    signs that occur only."""
    return pass_counts(passed, {"forward": first_vx > 0, "backward": first_vx < 0, "none": first_vx == 0})


def move_counts(moves: np.ndarray, counted: np.ndarray) -> dict[str, int]:
    """How many of the ``counted`` robots' curriculum moves (+1 / 0 / -1) went up, stayed and went down."""
    m = moves[counted]
    return {"up": int((m > 0).sum()), "stay": int((m == 0).sum()), "down": int((m < 0).sum())}


@torch.no_grad()
def evaluate_rows(checkpoint: str | Path, per_row: int = 4, device: str | None = None, seed: int = 0,
                  speed: float = 0.9, time_s: float | None = None, domain_rand: bool = False,
                  overrides: list[str] | None = None, config: str | Path | None = None,
                  commands: str = "straight") -> dict[str, Any]:
    """Run ``per_row`` robots on each curriculum row of the checkpoint's config (or of ``config``, an experiment
    YAML: e.g. the walking policy a leap run starts from, on the leap curriculum) for ``time_s`` (default 8 s
    straight (backwards with ``commands="backward"``), one episode with ``commands="train"``); returns a
    JSON-ready dict."""
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    from ..envs.locomotion import LocomotionEnv
    from ..learn.checkpoint import checkpoint_iteration
    from ..learn.ppo import load_policy
    from .skills import eval_config, resolve_checkpoint

    if commands not in COMMANDS:
        raise ValueError(f"commands must be one of {', '.join(COMMANDS)}, got {commands!r}")
    train = commands == "train"
    t0 = time.perf_counter()
    ckpt, cfg_path = resolve_checkpoint(checkpoint, config)
    base = ["env.curriculum.enabled=true", "env.curriculum.hard_fraction=0.0"]  # every world on the row it is put on
    cfg = eval_config(cfg_path, None, device, seed, domain_rand, [*base, *(overrides or [])],
                      always_terminating=(), long_episodes=not train, hard_dynamics=False)
    if not cfg.env.terrain.kinds:
        raise ValueError("eval rows needs a curriculum terrain (env.terrain.kinds is empty)")
    rows = int(cfg.env.terrain.rows)
    cfg.env.num_envs = rows * per_row
    env = LocomotionEnv(cfg.env)
    row_of = torch.arange(rows, device=env.device).repeat_interleave(per_row)
    env.terrain_level.copy_(row_of)
    td = env.reset()  # no episode has run: the curriculum keeps the rows just set
    policy = load_policy(ckpt, env, cfg.ppo.device)
    sign = -1.0 if commands == "backward" else 1.0
    if not train:  # straight ahead (or back), as spawned
        env.set_commands(torch.tensor([[sign * float(speed), 0.0]]), env.base_yaw.clone())
    first_vx = env.commands[:, 0].cpu().numpy().copy()  # the commands of the first resampling period
    if time_s is None:
        time_s = float(cfg.env.terminations.episode_length_s) if train else 8.0
    start = env.base_pos_w[:, :2].clone()
    ahead = torch.stack([torch.cos(env.base_yaw), torch.sin(env.base_yaw)], dim=1)  # each spawn's facing
    n = env.num_envs
    reach = torch.zeros(n, device=env.device)
    advance = torch.zeros(n, device=env.device)  # along the spawn's facing at the trial's last counted step
    ended = torch.zeros(n, dtype=torch.bool, device=env.device)
    gone = torch.zeros(n, dtype=torch.bool, device=env.device)  # diverged: no curriculum move counted
    moves = torch.zeros(n, dtype=torch.long, device=env.device)
    cause = [""] * n
    steps = max(1, int(round(time_s / env.step_dt)))
    t_build = time.perf_counter() - t0
    torch.manual_seed(seed)  # the sampled actions (--commands train) draw from torch's global generator
    # train: sampled actions and the episode's end by any cause (a timeout too) ends the robot's trial
    with set_exploration_type(ExplorationType.RANDOM if train else ExplorationType.DETERMINISTIC):
        every = max(1, int(round(5.0 / env.step_dt)))  # a progress line on stderr every 5 simulated seconds
        for k in range(steps):
            if k and k % every == 0:
                print(f"eval rows: {k * env.step_dt:.0f} of {steps * env.step_dt:.0f} s simulated, "
                      f"{time.perf_counter() - t0 - t_build:.0f} s", file=sys.stderr, flush=True)
            td = policy.actor(td)
            out = env.step(td)["next"]
            term = out["terminated"].reshape(-1)
            disp = env.base_pos_w[:, :2] - start
            d = torch.norm(disp, dim=1).nan_to_num_(nan=0.0)
            reach, newly, diverged = track_step(reach, ended, d, out["done"].reshape(-1) if train else term,
                                                env.diverged)
            along = (disp * ahead).sum(dim=1).nan_to_num_(nan=0.0)
            advance = torch.where(ended | diverged, advance, along)  # frozen once the trial ends
            # the row change of an episode ending now (the env resets it only when stepped by a collector)
            moves = torch.where(newly, env.curriculum_moves(), moves)
            idx = torch.nonzero(newly & term).flatten().tolist()
            for i, c in zip(idx, env.termination_causes(idx) if idx else []):
                cause[i] = c or "terminated"
            for i in torch.nonzero(diverged).flatten().tolist():
                cause[i] = "diverged"
            ended |= newly | diverged
            gone |= diverged
            td = out
    tiles = env.tiles
    half = 0.5 * float(tiles["tile_size_m"])
    # robots still on their first episode: the move the curriculum would make if it ended now
    moves = torch.where(~ended, env.curriculum_moves(), moves)
    moves_np, counted_np = moves.cpu().numpy(), (~gone).cpu().numpy()
    reach_np = reach.cpu().numpy()
    advance_np = advance.cpu().numpy()  # negative: behind the spawn
    term_np = np.array([bool(c) for c in cause])
    kind_of = np.array(tiles["kinds"])[env.terrain_col.cpu().numpy()]  # each robot's tile kind (its column's)
    obstacles = row_obstacle_range(tiles)
    rows_out = []
    for r in range(rows):
        w = np.arange(r * per_row, (r + 1) * per_row)
        passed = reach_np[w] > half
        failures: dict[str, int] = {}
        for i in w[~passed & term_np[w]]:
            failures[cause[i]] = failures.get(cause[i], 0) + 1
        by_kind = pass_counts(passed, {str(k): kind_of[w] == k for k in dict.fromkeys(kind_of[w])})
        rows_out.append({"row": r, "difficulty": round(float(tiles["difficulty"][r]), 4), "obstacles_m": obstacles[r],
                         "passed": int(passed.sum()), "trials": per_row, "pass_rate": float(passed.mean()),
                         "stopped": int((~passed & ~term_np[w]).sum()),
                         "mean_reach_m": round(float(reach_np[w].mean()), 3),
                         "mean_advance_m": round(float(advance_np[w].mean()), 3), "failures": failures,
                         "by_kind": by_kind, "curriculum": move_counts(moves_np[w], counted_np[w])})
        if train:
            rows_out[-1]["by_command"] = command_split(passed, first_vx[w])
    return {"checkpoint": str(ckpt), "iteration": checkpoint_iteration(ckpt),
            "config": str(cfg_path), "device": str(env.device),
            "kinds": list(cfg.env.terrain.kinds), "rows": rows,
            "per_row": per_row, "seed": seed, "commands": commands,
            "speed_mps": None if train else sign * float(speed),
            "time_s": steps * env.step_dt,
            "domain_rand": bool(domain_rand), "pass_distance_m": half, "build_s": round(t_build, 2),
            "rollout_s": round(time.perf_counter() - t0 - t_build, 2), "host": host_info(str(env.device)),
            "overrides": list(overrides or []), "results": rows_out}


def write_rows_report(result: dict[str, Any], out: str | Path) -> dict[str, Path]:
    """Write rows.json, rows.md (a table) and rows.png (pass and stop rates per row) into ``out``."""
    from .skills import checkpoint_text, failures_text, overrides_lines, start_report

    paths = start_report(result, out, "rows")
    how = (f"the training commands and sampled actions for {result['time_s']:.1f} s (each robot's first episode)"
           if result.get("commands") == "train" else
           f"{abs(result['speed_mps'])} m/s straight {'backwards' if result['speed_mps'] < 0 else 'ahead'} for "
           f"{result['time_s']:.1f} s")
    split = any("by_command" in r for r in result["results"])  # train reports from 2026-12-25c on
    lines = ["# Curriculum rows", "", f"{checkpoint_text(result)}, terrain {', '.join(result['kinds'])}, "
             f"{result['per_row']} robots a row, {how}, passed = beyond {result['pass_distance_m']:.1f} m, "
             f"curriculum = the row change at the episode's end (or now), seed {result['seed']}, "
             f"device {result['device']}", "",
             host_text(result.get("host")), "", *overrides_lines(result),
             "| row | difficulty | obstacles [m] | passed | stopped | reach [m] | failures | passed by kind "
             "| curriculum up / stay / down |" + (" passed by first command |" if split else ""),
             "| --- " * (10 if split else 9) + "|"]
    for r in result["results"]:
        fails = failures_text(r["failures"])
        kinds = passes_text(r["by_kind"])
        c = r["curriculum"]
        span = r.get("obstacles_m")  # none in reports written before 2026-12-24
        span = f"{span[0]:.2f}-{span[1]:.2f}" if span else "-"
        by_cmd = passes_text(r.get("by_command", {}))
        lines.append(f"| {r['row']} | {r['difficulty']:.2f} | {span} | {r['passed']}/{r['trials']} | {r['stopped']} | "
                     f"{r['mean_reach_m']:.2f} | {fails} | {kinds} | {c['up']} / {c['stay']} / {c['down']} |"
                     + (f" {by_cmd or '-'} |" if split else ""))
    paths["md"].write_text("\n".join(lines) + "\n")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    res = result["results"]
    x = [r["row"] for r in res]
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(x, [r["pass_rate"] for r in res], "o-", label="passed")
    ax.plot(x, [r["stopped"] / r["trials"] for r in res], "s--", label="stopped")
    ax.plot(x, [r["curriculum"]["down"] / r["trials"] for r in res], "v:", label="curriculum down")
    ax.set_xlabel("curriculum row")
    ax.set_ylabel("fraction of robots")
    ax.set_ylim(-0.05, 1.05)
    ax.set_title(", ".join(result["kinds"]))
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(paths["png"], dpi=100)
    plt.close(fig)
    return paths
