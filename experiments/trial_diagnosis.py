"""What the trials of ``quadwarp eval skills`` went through, by outcome, and what those that end "diverged" (runaway
or non-finite physics) met: the same lanes, draws and policy as the evaluation, with MuJoCo Warp's per-world overflow
flags (``Data.overflow``: constraint rows past ``njmax``, contacts past ``nconmax``, a height-field pair past its 50
prisms, CCD) cleared and read at every policy step, beside each world's constraint rows, base speed, fastest joint
and the trunk's clearance from the terrain.

    python experiments/trial_diagnosis.py [--checkpoint checkpoints/climb/policy.pt] [--skill climb]
        [--params 0.45] [--trials 100] [--seed 0] [--time-limit 10] [--last 5] [--watch W ...] [--block-boxes]
        [--margin 0.1] [--device cpu] [--out FILE.json] [KEY=VALUE ...]

Prints JSON: the evaluation's outcome counts; for every live policy step, the share with each overflow flag, apart
for the worlds that diverged and the others; per trial outcome, how many worlds and steps had a contact deeper than
``DEEP_M`` and which shape pairs those were (and at what height), which robot shapes were in contact at the trials'
last step, and the ``trunk_clearance`` reward's value at ``--margin`` (its mean over the live steps and over each
trial's last ``LAST_S``: what the term would charge, and how much more before a trunk contact than in a success); for
each diverged world, its last ``--last`` steps (base height above the ground and pitch, base speed, fastest joint and
its speed, constraint rows, overflow flags, robot shapes in contact) and, for the ``--watch`` worlds, each contact of
those steps (the pair, its distance, its height).
World w is trial w % trials of parameter w // trials.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))


LAST_S = 0.5
"""The end of a trial that ``clearance_by_outcome`` also averages over [s]."""

DEEP_M = 0.05
"""A contact this deep [m] is no resting contact (the feet's spheres have radius 0.022 m, the trunk is 0.11 m high)."""


class StepLog:
    """Per policy step and world: overflow bits, constraint rows, base speed, fastest joint, live flag, and the
    first step each world diverged at (the step's ``on_step`` of :func:`evaluate_skills`)."""

    def __init__(self, watch: tuple[int, ...] = (), keep: int = 6, margin: float = 0.1) -> None:
        self.watch, self.keep, self.margin = set(watch), keep, margin
        self.watched: dict[int, list[list[dict]]] = {w: [] for w in watch}
        """For each watched world, its contacts of the last ``keep`` steps (the step's last physics substep)."""
        self.rows: dict[str, list[np.ndarray]] = {k: [] for k in
                                                  ("overflow", "nefc", "speed", "qd_max", "qd_arg", "height",
                                                   "pitch", "live", "deep", "shortfall")}
        self.contacts: list[np.ndarray] = []
        self.deep_events: list[tuple[int, int, str, float, float]] = []
        """Each contact deeper than ``DEEP_M``: (step, world, its pair's names, distance, height)."""
        self.diverged_at: np.ndarray | None = None
        self.shape_names: list[str] = []
        self.to_shape: np.ndarray | None = None
        """MuJoCo geom -> Newton shape per world (fixed once the model is built), read at the first step."""
        self.shape_stride = 0
        self.joint_names: list[str] = []
        self.prev_done: torch.Tensor | None = None
        self.script = None
        self.dt = 0.02

    def __call__(self, env, script) -> None:
        import warp as wp

        from quadwarp.envs.rewards import trunk_clearance

        d = env.sim.solver.mjw_data
        overflow = wp.to_torch(d.overflow)
        n = env.num_envs
        qd = env.joint_vel.abs()
        g = env.projected_gravity
        if self.prev_done is None:
            self.prev_done = torch.zeros(n, dtype=torch.bool, device=qd.device)
        live_t = ~self.prev_done  # trials going into this step (some end with it)
        self.prev_done = script.done.clone()
        live = live_t.cpu().numpy()
        self.rows["overflow"].append(overflow.cpu().numpy()[:n].copy())
        self.rows["nefc"].append(wp.to_torch(d.nefc).cpu().numpy()[:n].copy())
        self.rows["speed"].append(env.sim.body_qd[:, 0, :3].norm(dim=1).cpu().numpy())
        self.rows["qd_max"].append(qd.max(1).values.cpu().numpy())
        self.rows["qd_arg"].append(qd.argmax(1).cpu().numpy())
        self.rows["height"].append(env.base_height.cpu().numpy().copy())
        self.rows["pitch"].append(torch.rad2deg(torch.atan2(g[:, 0], -g[:, 2])).cpu().numpy())
        self.rows["live"].append(live)
        self.rows["shortfall"].append(trunk_clearance(env, self.margin).cpu().numpy())
        self.contacts.append((env.contact_force_norm > 1.0).cpu().numpy())
        if self.diverged_at is None:
            self.diverged_at = np.full(n, -1)
            self.dt = env.step_dt
            self.shape_names = list(env.sim.shape_names[:env.sim.shapes_per_world])
            self.to_shape, self.shape_stride = env.sim.solver.mjc_geom_to_newton_shape.numpy(), env.sim.shape_stride
            self.joint_names = [j.removesuffix("_joint") for j in env.sim.spec.joint_names]
        newly = (env.diverged & live_t).cpu().numpy() & (self.diverged_at < 0)  # a trial's end, not after it
        self.diverged_at[newly] = len(self.rows["live"]) - 1
        self.script = script
        nacon = int(d.nacon.numpy()[0])  # the step's contacts, read once
        world, dist = d.contact.worldid.numpy()[:nacon], d.contact.dist.numpy()[:nacon]
        is_deep = dist < -DEEP_M
        self.rows["deep"].append(np.bincount(world[is_deep], minlength=n)[:n])
        deep = np.nonzero(is_deep & (world < n))[0]
        if len(deep) or self.watch:
            geom, pos = d.contact.geom.numpy()[:nacon], d.contact.pos.numpy()[:nacon]
            now = len(self.rows["live"]) - 1
            for k in deep:
                self.deep_events.append((now, int(world[k]), " | ".join(self._pair(world[k], geom[k])),
                                         float(dist[k]), float(pos[k][2])))
            if self.watch:
                self._contacts(world, dist, geom, pos)
        overflow.zero_()  # the flags accumulate; each step reads its own

    def outcomes(self) -> list[str]:
        """Each world's trial outcome: "success", or its failure reason ("timeout" for none)."""
        sc = self.script
        return ["success" if bool(ok) else (r or "timeout") for ok, r in zip(sc.success.tolist(), sc.reason)]

    def _pair(self, w: int, geoms) -> list[str]:
        """A contact's two shapes by name: the robot's shape names, "terrain" for the scene's shapes."""
        pair = []
        for g in geoms:
            sh = int(self.to_shape[w, g])
            local = sh - w * self.shape_stride
            pair.append(self.shape_names[local] if 0 <= local < len(self.shape_names)
                        else "terrain" if sh >= 0 else f"geom{g}")
        return pair

    def _contacts(self, world: np.ndarray, dist: np.ndarray, geom: np.ndarray, pos: np.ndarray) -> None:
        """The watched worlds' contacts this step (the step's contacts' worlds, distances, geoms and points)."""
        now = len(self.rows["live"]) - 1
        for w, steps in self.watched.items():
            if 0 <= self.diverged_at[w] < now:  # kept as they were when its trial diverged
                continue
            rows = [{"pair": self._pair(w, geom[k]), "dist_m": round(float(dist[k]), 4),
                     "z_m": round(float(pos[k][2]), 3)} for k in np.nonzero(world == w)[0]]
            steps.append(rows)
            del steps[:-self.keep]


def last_live_step(live: np.ndarray) -> np.ndarray:
    """(N,) the last step on which each world's trial was live (``live`` (steps, N) bool): where it ended."""
    return live.shape[0] - 1 - np.argmax(live[::-1], axis=0)


def clearance_by_outcome(shortfall: np.ndarray, live: np.ndarray, outcomes: list[str],
                         last_steps: int) -> dict[str, dict[str, float]]:
    """Per trial outcome: the ``trunk_clearance`` value (N per step, ``shortfall`` (steps, N)) averaged over the live
    steps, the share of those where it is not 0, and its mean over each trial's last ``last_steps`` live steps."""
    out = {}
    oc = np.array(outcomes)
    end = last_live_step(live)
    for o in sorted(set(outcomes)):
        w = np.nonzero(oc == o)[0]
        vals = shortfall[:, w][live[:, w]]
        tail = [shortfall[max(0, end[i] - last_steps + 1):end[i] + 1, i].mean() for i in w]
        out[o] = {"worlds": len(w), "mean": round(float(vals.mean()), 5) if len(vals) else 0.0,
                  "steps_nonzero": round(float((vals > 0).mean()), 4) if len(vals) else 0.0,
                  "mean_at_end": round(float(np.mean(tail)), 5)}
    return out


def deep_by_outcome(deep: np.ndarray, live: np.ndarray, outcomes: list[str]) -> dict[str, dict[str, float]]:
    """Per trial outcome: its worlds, the share of them with a contact deeper than ``DEEP_M`` on some live step,
    and the share of their live steps with one."""
    out = {}
    oc = np.array(outcomes)
    for o in sorted(set(outcomes)):
        w = oc == o
        m = live[:, w]
        hit = (deep[:, w] > 0) & m
        out[o] = {"worlds": int(w.sum()), "worlds_with_deep": round(float(hit.any(0).mean()), 3),
                  "steps_with_deep": round(float(hit.sum() / max(int(m.sum()), 1)), 5)}
    return out


def deep_pairs_by_outcome(events: list[tuple[int, int, str, float, float]], live: np.ndarray,
                          outcomes: list[str]) -> dict[str, dict[str, dict]]:
    """Per trial outcome and shape pair: the contacts deeper than ``DEEP_M`` on live steps (``events``: step, world,
    pair, distance, height), the worlds they came in, the deepest, and the heights they were at: which shape sank
    into what, and where (the top of a climb block, its foot, the ground)."""
    out: dict[str, dict[str, dict]] = {}
    for step, w, pair, dist, z in events:
        if not live[step, w]:
            continue
        e = out.setdefault(outcomes[w], {}).setdefault(pair, {"contacts": 0, "worlds": set(), "deepest_m": 0.0,
                                                              "z_m": [round(z, 3)] * 2})
        e["contacts"] += 1
        e["worlds"].add(w)
        e["deepest_m"] = min(e["deepest_m"], round(dist, 4))
        e["z_m"] = [min(e["z_m"][0], round(z, 3)), max(e["z_m"][1], round(z, 3))]
    for pairs in out.values():
        for e in pairs.values():
            e["worlds"] = len(e["worlds"])
    return {o: dict(sorted(p.items(), key=lambda kv: -kv[1]["contacts"])) for o, p in sorted(out.items())}


def contacts_at_end(contacts: np.ndarray, live: np.ndarray, outcomes: list[str],
                    names: list[str]) -> dict[str, dict[str, int]]:
    """Per trial outcome: how many of its worlds had each robot shape in contact (> 1 N) at their trial's last live
    step (a failed trial's terminating step): which shape a "trunk contact" was, the trunk box or the head's."""
    at_end = contacts[last_live_step(live), np.arange(live.shape[1])]  # (N, shapes)
    out: dict[str, dict[str, int]] = {}
    for o in sorted(set(outcomes)):
        w = np.array(outcomes) == o
        counts = at_end[w].sum(0)
        out[o] = {names[i]: int(c) for i, c in enumerate(counts) if c}
    return out


def flag_names(bits: int) -> list[str]:
    from mujoco_warp import OverflowType

    return [f.name for f in OverflowType if f.name not in ("NONE", "ALL") and bits & int(f)]


def main(argv: list[str] | None = None) -> dict:
    from quadwarp.eval.skills import evaluate_skills
    from quadwarp.fileio import emit_json

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--checkpoint", default=str(REPO / "checkpoints" / "climb" / "policy.pt"))
    ap.add_argument("--skill", default="climb")
    ap.add_argument("--params", type=float, nargs="+", default=[0.45])
    ap.add_argument("--trials", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--time-limit", type=float, default=10.0, help="seconds to cross (default: 10)")
    ap.add_argument("--last", type=int, default=5, help="steps before the divergence to show (default: 5)")
    ap.add_argument("--watch", type=int, nargs="*", default=[],
                    help="worlds whose contacts (pair, distance, height) to show for the last steps")
    ap.add_argument("--block-boxes", action="store_true", help="climb blocks as boxes (eval skills --block-boxes)")
    ap.add_argument("--margin", type=float, default=0.1,
                    help="the trunk_clearance reward's margin to report it at [m] (default: 0.1)")
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--out", default=None, help="also write the JSON here")
    ap.add_argument("overrides", nargs="*", metavar="KEY=VALUE")
    args = ap.parse_args(argv)
    if args.trials < 1 or args.last < 1:
        ap.error("--trials and --last must be at least 1")
    if args.margin <= 0:
        ap.error("--margin must be > 0")
    worlds = args.trials * len(args.params)
    if any(not 0 <= w < worlds for w in args.watch):
        ap.error(f"--watch: worlds are 0-{worlds - 1} ({args.trials} trials x {len(args.params)} parameters)")

    log = StepLog(tuple(args.watch), args.last + 1, args.margin)
    # the env measures the trunk's clearance only with the term on; a reward weight changes no trial
    over = ["env.rewards.trunk_clearance.weight=-1.0"] + list(args.overrides)
    res = evaluate_skills(args.checkpoint, [args.skill], trials=args.trials, device=args.device, seed=args.seed,
                          params={args.skill: args.params}, time_limit_s=args.time_limit,
                          overrides=over, block_boxes=args.block_boxes, on_step=log)
    rows = {k: np.stack(v) for k, v in log.rows.items()}  # (steps, N)
    contacts = np.stack(log.contacts)  # (steps, N, shapes)
    div_at = log.diverged_at
    shape_names, joint_names = log.shape_names, log.joint_names
    live = rows["live"].astype(bool)
    outcomes = log.outcomes()
    div = div_at >= 0
    from mujoco_warp import OverflowType

    def share(mask: np.ndarray) -> dict[str, float]:
        m = live & mask[None, :]
        steps = int(m.sum())
        out = {"steps": steps}
        for f in OverflowType:
            if f.name in ("NONE", "ALL"):
                continue
            hit = int(((rows["overflow"] & int(f)) != 0)[m].sum())
            if hit:
                out[f.name] = round(hit / max(steps, 1), 5)
        out["nefc_max"] = int(rows["nefc"][m].max()) if steps else 0
        out["deep_contact_steps"] = int((rows["deep"][m] > 0).sum())
        return out

    worlds = []
    for w in np.nonzero(div)[0]:
        t = int(div_at[w])
        steps = []
        for s in range(max(0, t - args.last), t + 1):
            steps.append({"step": s, "height_m": round(float(rows["height"][s, w]), 3),
                          "pitch_deg": round(float(rows["pitch"][s, w]), 1),
                          "base_speed_mps": round(float(rows["speed"][s, w]), 2),
                          "fastest_joint": joint_names[int(rows["qd_arg"][s, w])],
                          "joint_speed_radps": round(float(rows["qd_max"][s, w]), 1),
                          "nefc": int(rows["nefc"][s, w]), "overflow": flag_names(int(rows["overflow"][s, w])),
                          "in_contact": [shape_names[i] for i in np.nonzero(contacts[s, w])[0]]})
        entry = {"world": int(w), "diverged_at_step": t, "last_steps": steps}
        if int(w) in log.watched:
            entry["contacts_last_steps"] = log.watched[int(w)]
        worlds.append(entry)
    out = {"checkpoint": args.checkpoint, "iteration": res["iteration"], "skill": args.skill, "params": args.params,
           "trials": args.trials, "seed": args.seed, "block_boxes": args.block_boxes,
           "outcomes": {f"{r['param']:.2f}": {"successes": r["successes"], **r["failures"]}
                        for r in res["skills"][args.skill]["results"]},
           "overflow_share": {"diverged_worlds": share(div), "other_worlds": share(~div)},
           "deep_contacts": deep_by_outcome(rows["deep"], live, outcomes),
           "deep_pairs": deep_pairs_by_outcome(log.deep_events, live, outcomes),
           "contacts_at_end": contacts_at_end(contacts, live, outcomes, shape_names),
           "trunk_clearance": {"margin_m": args.margin, "last_s": LAST_S,
                               "by_outcome": clearance_by_outcome(rows["shortfall"], live, outcomes,
                                                                  max(1, round(LAST_S / log.dt)))},
           "diverged": worlds}
    emit_json(out, args.out, indent=1)
    return out


if __name__ == "__main__":
    main()
