"""Our PPO (quadwarp.learn.ppo.PPOTrainer) against rsl_rl's PPO (rsl-rl-lib OnPolicyRunner) on the same env.

    python experiments/compare_rsl_rl.py --config configs/locomotion/walk.yaml --env-steps 50e6 \
        [--num-envs 4096] [--device cuda:0] [--toy] [--out DIR] [--learners ours,rsl_rl] [KEY=VALUE ...]

Both learners get the same env (a fresh instance each, same seed), the same total env-steps (the same number
of iterations of num_envs x num_steps_per_env) and the same hyperparameters, taken from the config's ``ppo``
section: rollout length, epochs, minibatches, KL-adaptive lr (1e-5..1e-2), clip, gamma, lambda, value / entropy
coefficients, grad-norm clip (actor and critic each, as rsl_rl 5.x), clipped value loss, advantage normalization
over the rollout, ELU MLPs of ``actor_hidden_dims`` / ``critic_hidden_dims`` ([512, 256, 128]), state-independent
log-std Gaussian with ``init_noise_std``, running observation normalization.

Fairness choices:

* Inputs: rsl_rl's MLPModel takes 1D groups only, so the comparison feeds the proprioception "policy" (45) to
  the actor and "critic" (48) to the critic on both sides and sets ``ppo.model.use_map=false`` on ours (our CNN
  map encoder has no rsl_rl twin with the same layers). Pass ``ppo.model.use_map=true`` to see ours with the map
  anyway; the summary then records that the inputs differ.
* Gradient clipping: rsl_rl 5.x clips the actor's and the critic's gradients apart, so ours runs with
  ``ppo.clip_grad_per_network=true`` here (its default is one norm over all parameters, as rsl_rl 1.x).
* Observation normalization: rsl_rl does not clamp normalized observations, ours by default to +-5, and divides by
  ``std + eps``, ours by default by ``sqrt(var + eps)``, so ours runs with ``ppo.model.obs_clip=0
  ppo.model.obs_norm_eps_on=std`` here (other values: the summary says they are not like for like).
* Minibatches: rsl_rl splits the rollout into minibatches once per update and reuses the split every epoch, ours by
  default draws a new one each epoch, so ours runs with ``ppo.shuffle_each_epoch=false`` here.
* Time-outs: rsl_rl adds ``gamma * V(s_t)`` to a timed-out step's reward and ends the return there, ours by default
  bootstraps from the value of the episode's final observation, so ours runs with ``ppo.timeout_bootstrap=current``
  here (added 2026-12-13, after the exact-KL runs at three seeds still learned ~7 % less; earlier runs had "next").
* Curves are computed identically for both: per iteration, the mean return / length of the episodes that end
  in it and the mean per-step reward (our trainer's bookkeeping; the adapter repeats it for rsl_rl), and each
  learner's own mean action std and learning rate at the end of the update.
* Timing: per iteration, rollout + update (ours: ``collection_s + learn_s``, rsl_rl: ``collect_time +
  learn_time``); both end on a host sync. Throughput ("mean_steps_per_s") is env-steps / time over all
  iterations but the first (which compiles kernels / captures CUDA graphs). No logging inside the timed part:
  our TensorBoard is off, rsl_rl gets no log_dir (no writer, no checkpoints), its per-step NaN check is off.
* Curriculum: on the Newton env the returns of the curves depend on the curriculum row each learner's robots have
  reached (a learner that climbs faster meets harder terrain), so the curves carry the mean row
  (``terrain_level``) and, after training, both final policies act deterministically on one fresh env with every
  row alike and no curriculum moves (``--eval-steps``, ``EVAL_OVERRIDES``): its mean per-step reward, fall rate and
  tracking error compare the policies themselves (``summary["eval"]``, each learner's ``eval.json``).
* Learners run one after the other in this process (``--learners`` picks; order as given, ours first by
  default). Each writes ``<out>/<learner>/curve.csv`` and ``runtime.json`` (torch, rsl-rl-lib, device, card); a
  learner not run this time is read back from there, so the two can also run in separate processes (e.g. at once
  on one GPU, ``experiments/gpu/side_by_side.sh``) and be joined (``experiments/join_compare.py``: both folders into
  one, then ``--learners ""``); the summary's ``runtime`` tells where each ran.
"""

from __future__ import annotations

import argparse
import csv
import gc
import json
import math
import shutil
import sys
import time
from pathlib import Path

import torch

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from quadwarp.config import to_dict  # noqa: E402
from quadwarp.fileio import finite_or_none, write_bytes_atomic  # noqa: E402
from quadwarp.learn.ppo import PPOConfig  # noqa: E402
from quadwarp.learn.segments import device_name  # noqa: E402
from quadwarp.learn.train import TrainConfig, resolve  # noqa: E402

LEARNERS = ("ours", "rsl_rl")
CURVE_COLUMNS = ["iteration", "env_steps", "mean_return", "mean_episode_length", "mean_step_reward", "episodes",
                 "iteration_s", "wall_s", "steps_per_s", "terrain_level", "action_std", "learning_rate"]
EVAL_OVERRIDES = ["env.curriculum.enabled=false", "env.curriculum.max_init_level=1000", "env.domain_rand.enabled=false"]
"""The final evaluation's env (Newton env): every curriculum row equally, no curriculum moves, no randomization."""
SCRIPT_OVERRIDES = ("ppo.model.use_map=false", "ppo.clip_grad_per_network=true", "ppo.model.obs_clip=0",
                    "ppo.model.obs_norm_eps_on=std", "ppo.shuffle_each_epoch=false", "ppo.timeout_bootstrap=current",
                    "ppo.tensorboard=false")
"""Set before the command line's overrides (the fairness choices above); the summary's ``overrides`` lists both."""


def rsl_rl_train_cfg(p: PPOConfig, flatten_map: bool = False) -> dict:
    """rsl_rl 5.x OnPolicyRunner config with the hyperparameters of our PPOConfig."""
    m = p.model
    actor_groups = ["policy", "map"] if flatten_map else ["policy"]
    critic_groups = ["critic", "map"] if flatten_map else ["critic"]
    return {
        "num_steps_per_env": p.num_steps_per_env,
        "save_interval": 10 ** 9,
        "check_for_nan": False,
        "logger": "tensorboard",
        "obs_groups": {"actor": actor_groups, "critic": critic_groups},
        "algorithm": {
            "class_name": "PPO",
            "num_learning_epochs": p.num_learning_epochs,
            "num_mini_batches": p.num_mini_batches,
            "clip_param": p.clip_param,
            "gamma": p.gamma,
            "lam": p.lam,
            "value_loss_coef": p.value_loss_coef,
            "entropy_coef": p.entropy_coef,
            "learning_rate": p.learning_rate,
            "max_grad_norm": p.max_grad_norm,
            "optimizer": "adam",
            "use_clipped_value_loss": p.use_clipped_value_loss,
            "schedule": p.schedule,
            "desired_kl": p.desired_kl,
            "normalize_advantage_per_mini_batch": False,
        },
        "actor": {
            "class_name": "MLPModel",
            "hidden_dims": list(m.actor_hidden_dims),
            "activation": m.activation,
            "obs_normalization": m.normalize_obs,
            "distribution_cfg": {"class_name": "GaussianDistribution", "init_std": m.init_noise_std,
                                 "std_type": "log"},
        },
        "critic": {
            "class_name": "MLPModel",
            "hidden_dims": list(m.critic_hidden_dims),
            "activation": m.activation,
            "obs_normalization": m.normalize_obs,
        },
    }


def mismatches(p: PPOConfig) -> list[str]:
    """Settings of ours that rsl_rl cannot mirror (the comparison is then not like for like)."""
    out = []
    if p.model.use_map:
        out.append("ours uses the elevation map (CNN), rsl_rl's MLP does not")
    if (p.min_lr, p.max_lr) != (1.0e-5, 1.0e-2):
        out.append(f"rsl_rl's adaptive lr is bounded by [1e-5, 1e-2], ours by [{p.min_lr}, {p.max_lr}]")
    if not p.normalize_advantage:
        out.append("rsl_rl always normalizes advantages over the rollout, ours is set not to")
    if not p.clip_grad_per_network:
        out.append("rsl_rl 5.x clips the actor's and the critic's gradients apart, ours over all parameters at once")
    if p.model.normalize_obs and p.model.obs_clip > 0:
        out.append(f"ours clamps normalized observations to +-{p.model.obs_clip:g} (ppo.model.obs_clip), rsl_rl does "
                   "not")
    if p.model.normalize_obs and p.model.obs_norm_eps_on != "std":
        out.append("rsl_rl's normalizer divides by std + eps, ours by sqrt(var + eps) (ppo.model.obs_norm_eps_on)")
    if p.timeout_bootstrap != "current":
        out.append("rsl_rl bootstraps a time-out with gamma * V(s_t) in its reward, ours with the value of the final "
                   "observation (ppo.timeout_bootstrap)")
    if p.shuffle_each_epoch:
        out.append("rsl_rl splits the rollout into minibatches once per update, ours anew every epoch "
                   "(ppo.shuffle_each_epoch)")
    return out


def make_env(cfg: TrainConfig, toy: bool):
    if toy:
        from quadwarp.learn.toy_env import ToyLocomotionEnv

        return ToyLocomotionEnv(num_envs=cfg.env.num_envs, seed=cfg.env.seed, device=cfg.ppo.device)
    from quadwarp.envs.locomotion import LocomotionEnv

    return LocomotionEnv(cfg.env)


def _free(*objs) -> None:
    for o in objs:
        close = getattr(o, "close", None)
        if callable(close):
            try:
                close()
            except Exception:  # noqa: BLE001 - best effort before the next learner builds its env
                pass
    del objs
    gc.collect()
    if torch.cuda.is_available():
        torch.cuda.empty_cache()


def _terrain_level(env) -> float:
    """The env's own mean curriculum row (its ``extras``, as our trainer logs it as ``env/terrain_level``)."""
    return _num((getattr(env, "extras", None) or {}).get("terrain_level"))


@torch.no_grad()
def evaluate(cfg: TrainConfig, act, steps: int, toy: bool) -> dict:
    """Both learners' final policies, acting deterministically (``act``: observation groups -> actions), on the same
    fresh env: seed ``env.seed + 1000`` (starts and commands no training run saw) and, on the Newton env,
    ``EVAL_OVERRIDES`` (all curriculum rows alike: the curves' returns depend on the row each learner's curriculum
    reached, this does not). Returns the mean per-step reward, the mean return and length of the episodes that
    ended, the fall rate (episodes ended by a termination / episodes ended) and, on the Newton env, the mean linear
    velocity tracking error [m/s]."""
    from quadwarp.learn.rsl_rl_adapter import RslRlVecEnv

    cfg.env.seed += 1000
    env = make_env(cfg, toy)
    try:
        env.set_seed(cfg.env.seed)
    except NotImplementedError:
        pass
    vec = RslRlVecEnv(env)
    obs = vec.get_observations()
    ended = torch.zeros(3, device=vec.device)  # episodes ended, of them terminations, tracking error sum
    for _ in range(steps):
        obs, _, dones, extras = vec.step(act(obs))
        d = dones.bool()
        ended[:2] += torch.stack([d.sum(), (d & ~extras["time_outs"].bool()).sum()])
        if not toy:
            ended[2] += (env.base_lin_vel[:, :2] - env.commands[:, :2]).norm(dim=1).mean()
    st = vec.pop_stats()
    n_end, n_term, err_sum = ended.tolist()
    _free(vec)
    return {"steps": steps, "num_envs": cfg.env.num_envs, "seed": cfg.env.seed,
            "overrides": [] if toy else EVAL_OVERRIDES, "mean_step_reward": st["mean_step_reward"],
            "mean_return": st["mean_return"], "mean_episode_length": st["mean_episode_length"],
            "episodes": st["episodes"], "fall_rate": n_term / n_end if n_end else 0.0,
            "mean_lin_vel_error_mps": err_sum / steps if not toy else None}


def run_ours(cfg: TrainConfig, iterations: int, out: Path, toy: bool, eval_cfg: TrainConfig | None = None,
             eval_steps: int = 0) -> tuple[list[dict], dict | None]:
    from quadwarp.learn.ppo import PPOTrainer

    cfg.ppo.max_iterations = iterations
    cfg.ppo.save_interval = iterations  # one checkpoint, at the end (outside the timed part)
    cfg.ppo.log_interval = max(1, iterations // 20)
    env = make_env(cfg, toy)
    run_dir = out / "ours" / "run"
    # the comparison's own scratch run: a new comparison into the same --out starts it afresh (its metrics.csv
    # would otherwise take the new rows after the old ones and the curve would mix two runs)
    shutil.rmtree(run_dir, ignore_errors=True)
    trainer = PPOTrainer(env, cfg.ppo, run_dir=run_dir, save_config_obj=cfg)
    trainer.learn()
    with (trainer.run_dir / "metrics.csv").open() as f:
        metrics = list(csv.DictReader(f))
    rows, wall = [], 0.0
    for r in metrics:
        it_s = float(r["collection_s"]) + float(r["learn_s"])
        wall += it_s
        steps = int(float(r["env_steps"])) - (int(float(rows[-1]["env_steps"])) if rows else 0)
        rows.append({"iteration": int(r["iteration"]), "env_steps": int(float(r["env_steps"])),
                     "mean_return": _num(r["mean_return"]), "mean_episode_length": _num(r["mean_episode_length"]),
                     "mean_step_reward": _num(r["mean_step_reward"]), "episodes": int(float(r["episodes"])),
                     "iteration_s": it_s, "wall_s": wall, "steps_per_s": steps / max(it_s, 1e-9),
                     "terrain_level": _num(r.get("env/terrain_level")), "action_std": _num(r.get("action_std")),
                     "learning_rate": _num(r.get("learning_rate"))})
    _free(env)
    result = None
    if eval_steps > 0:
        model = trainer.model.eval()  # the adapter names the actor's group "policy" whatever the policy_key
        result = evaluate(eval_cfg, lambda obs: model.policy_net(obs["policy"])[0], eval_steps, toy)
    _free(trainer)
    return rows, result


def run_rsl_rl(cfg: TrainConfig, iterations: int, toy: bool, eval_cfg: TrainConfig | None = None,
               eval_steps: int = 0) -> tuple[list[dict], dict | None]:
    from rsl_rl.runners import OnPolicyRunner

    from quadwarp.learn.rsl_rl_adapter import RslRlVecEnv

    torch.manual_seed(cfg.ppo.seed)  # same network-init seed as ours (different init scheme though)
    env = make_env(cfg, toy)
    try:
        env.set_seed(cfg.ppo.seed)  # ours seeds its env with seed + rank as well
    except NotImplementedError:
        pass
    vec = RslRlVecEnv(env)
    runner = OnPolicyRunner(vec, rsl_rl_train_cfg(cfg.ppo), log_dir=None, device=str(cfg.ppo.device))
    rows: list[dict] = []
    total = [0, 0.0]
    every = max(1, iterations // 20)
    original_log = runner.logger.log

    def log(it, start_it, total_it, collect_time, learn_time, action_std, learning_rate, **kwargs):
        st = vec.pop_stats()
        it_s = collect_time + learn_time
        total[0] += st["env_steps"]
        total[1] += it_s
        rows.append({"iteration": len(rows) + 1, "env_steps": total[0], "mean_return": st["mean_return"],
                     "mean_episode_length": st["mean_episode_length"], "mean_step_reward": st["mean_step_reward"],
                     "episodes": st["episodes"], "iteration_s": it_s, "wall_s": total[1],
                     "steps_per_s": st["env_steps"] / max(it_s, 1e-9), "terrain_level": _terrain_level(env),
                     "action_std": float(action_std.detach().mean()), "learning_rate": float(learning_rate)})
        if len(rows) % every == 0 or len(rows) == iterations:
            r = rows[-1]
            print(f"[rsl_rl] it {r['iteration']}/{iterations} steps {r['env_steps']} return {r['mean_return']:.4g} "
                  f"step reward {r['mean_step_reward']:.4g} {r['steps_per_s']:.0f} steps/s", flush=True)
        return original_log(it=it, start_it=start_it, total_it=total_it, collect_time=collect_time,
                            learn_time=learn_time, action_std=action_std, learning_rate=learning_rate,
                            **kwargs)

    runner.logger.log = log
    runner.learn(iterations)
    _free(vec)
    result = None
    if eval_steps > 0:
        result = evaluate(eval_cfg, runner.get_inference_policy(str(cfg.ppo.device)), eval_steps, toy)
    _free(runner)
    return rows, result


def _num(v) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return float("nan")


def write_curve(rows: list[dict], path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, CURVE_COLUMNS)
        w.writeheader()
        w.writerows(rows)


def read_curve(path: Path) -> list[dict]:
    with path.open() as f:
        return [{k: (int(float(v)) if k in ("iteration", "env_steps", "episodes") else _num(v)) for k, v in r.items()}
                for r in csv.DictReader(f)]


def _nanmean(xs) -> float:
    xs = [x for x in xs if isinstance(x, (int, float)) and math.isfinite(x)]
    return sum(xs) / len(xs) if xs else float("nan")


def summarize(rows: list[dict]) -> dict:
    n = len(rows)
    tail = rows[-max(1, math.ceil(0.1 * n)):]
    timed = rows[1:] if n > 1 else rows  # the first iteration compiles / captures: left out of throughput
    steps = sum(r["env_steps"] - (rows[i - 1]["env_steps"] if i else 0) for i, r in enumerate(rows) if r in timed)
    secs = sum(r["iteration_s"] for r in timed)
    return {"iterations": n, "env_steps": rows[-1]["env_steps"] if rows else 0,
            "final_mean_return": _nanmean(r["mean_return"] for r in tail),
            "final_mean_step_reward": _nanmean(r["mean_step_reward"] for r in tail),
            "final_mean_episode_length": _nanmean(r["mean_episode_length"] for r in tail),
            "final_action_std": _nanmean(r.get("action_std") for r in tail),
            "final_window_iterations": len(tail),
            "mean_steps_per_s": steps / secs if secs > 0 else float("nan"),
            "train_time_s": rows[-1]["wall_s"] if rows else 0.0}


def _ratio(a: float, b: float) -> float:
    return a / b if math.isfinite(a) and math.isfinite(b) and b != 0 else float("nan")


def plot(curves: dict[str, list[dict]], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    def has(key: str) -> bool:
        return any(math.isfinite(r.get(key, float("nan"))) for rows in curves.values() for r in rows)

    # (x key, y key, x label, y label) per panel; the curriculum row and the action std where the curves have them
    panels = [("env_steps", "mean_return", "env steps", "mean episode return"),
              ("wall_s", "mean_return", "wall-clock s (rollout + update)", "mean episode return"),
              ("env_steps", "steps_per_s", "env steps", "env steps / s")]
    panels += [("env_steps", k, "env steps", label) for k, label in
               (("terrain_level", "mean curriculum row"), ("action_std", "mean action std")) if has(k)]
    fig, axes = plt.subplots(1, len(panels), figsize=(5.3 * len(panels), 4.5))
    style = {"ours": dict(color="tab:blue", label="ours (quadwarp PPOTrainer)"),
             "rsl_rl": dict(color="tab:orange", label="rsl_rl OnPolicyRunner")}
    for ax, (xk, yk, xl, yl) in zip(axes, panels):
        for name, rows in curves.items():
            ax.plot([r[xk] for r in rows], [r.get(yk, float("nan")) for r in rows], **style[name])
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.grid(alpha=0.3)
        ax.legend()
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def rsl_rl_version() -> str | None:
    """The installed rsl-rl-lib's version (None without it)."""
    try:
        import importlib.metadata as md

        return md.version("rsl-rl-lib")
    except Exception:  # noqa: BLE001
        return None


def runtime_info(device: str) -> dict:
    """Where a learner ran: torch and rsl-rl-lib versions, the device and, on a GPU, the card's name."""
    dev = torch.device(device)
    return {"torch": torch.__version__, "rsl_rl_version": rsl_rl_version(), "device": str(dev),
            "card": device_name(str(dev)) if dev.type == "cuda" else None, "date": time.strftime("%Y-%m-%d")}


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", default=str(REPO / "configs/locomotion/walk.yaml"))
    ap.add_argument("--env-steps", type=float, required=True, help="env-steps per learner (e.g. 50e6)")
    ap.add_argument("--num-envs", type=int, default=None)
    ap.add_argument("--device", default=None)
    ap.add_argument("--toy", action="store_true", help="ToyLocomotionEnv instead of the Newton LocomotionEnv")
    ap.add_argument("--out", default=None, help="output folder (default runs/compare_rsl_rl/<time>)")
    ap.add_argument("--learners", default="ours,rsl_rl",
                    help="which to run, in this order; a learner left out is read from <out>/<name>/curve.csv")
    ap.add_argument("--eval-steps", type=int, default=1000,
                    help="steps of the final evaluation of both policies on one fresh env (0: none)")
    ap.add_argument("overrides", nargs="*", help="KEY=VALUE config overrides (env.* / ppo.*)")
    args = ap.parse_args(argv)

    run_now = [s.strip() for s in args.learners.split(",") if s.strip()]
    for s in run_now:
        if s not in LEARNERS:
            ap.error(f"unknown learner {s!r}: choose from {LEARNERS}")
    out = Path(args.out) if args.out else REPO / "runs" / "compare_rsl_rl" / time.strftime("%Y%m%d-%H%M%S")
    out.mkdir(parents=True, exist_ok=True)
    overrides = [*SCRIPT_OVERRIDES, *args.overrides]

    def fresh_cfg() -> TrainConfig:
        return resolve(args.config, overrides, args.num_envs, args.device)

    cfg = fresh_cfg()
    per_iter = cfg.env.num_envs * cfg.ppo.num_steps_per_env
    iterations = max(1, math.ceil(args.env_steps / per_iter))
    print(f"{iterations} iterations x {cfg.env.num_envs} envs x {cfg.ppo.num_steps_per_env} steps = "
          f"{iterations * per_iter} env-steps per learner on {cfg.ppo.device} ({'toy' if args.toy else 'locomotion'} env)",
          flush=True)

    curves: dict[str, list[dict]] = {}
    wall: dict[str, float] = {}
    evals: dict[str, dict] = {}
    if args.eval_steps > 0 and cfg.ppo.model.use_map:
        print("no final evaluation: ppo.model.use_map=true (the evaluation feeds the vector groups only)", flush=True)
        args.eval_steps = 0
    for name in run_now:
        t0 = time.perf_counter()
        eval_cfg = (resolve(args.config, [*overrides, *([] if args.toy else EVAL_OVERRIDES)], args.num_envs,
                            args.device) if args.eval_steps > 0 else None)
        rows, result = (run_ours(fresh_cfg(), iterations, out, args.toy, eval_cfg, args.eval_steps) if name == "ours"
                        else run_rsl_rl(fresh_cfg(), iterations, args.toy, eval_cfg, args.eval_steps))
        wall[name] = time.perf_counter() - t0
        write_curve(rows, out / name / "curve.csv")
        write_bytes_atomic(out / name / "runtime.json", json.dumps(runtime_info(str(cfg.ppo.device))).encode())
        curves[name] = rows
        if result is not None:
            evals[name] = result
            write_bytes_atomic(out / name / "eval.json", json.dumps(finite_or_none(result), indent=2).encode())
        else:  # an evaluation of an earlier run of this learner is not this run's
            (out / name / "eval.json").unlink(missing_ok=True)
    for name in LEARNERS:
        if name not in curves and (out / name / "curve.csv").is_file():
            curves[name] = read_curve(out / name / "curve.csv")
        if name not in evals and (out / name / "eval.json").is_file():
            evals[name] = json.loads((out / name / "eval.json").read_text())

    runtime = {name: json.loads((out / name / "runtime.json").read_text()) for name in curves
               if (out / name / "runtime.json").is_file()}  # a learner read back keeps where it ran
    stats = {name: summarize(rows) for name, rows in curves.items()}
    for name, secs in wall.items():
        stats[name]["process_wall_s"] = secs  # env build + training + checkpoint, for reference
    summary: dict = {"env": "toy" if args.toy else "locomotion", "config": str(args.config),
                     "overrides": overrides, "num_envs": cfg.env.num_envs, "device": str(cfg.ppo.device),
                     "iterations": iterations, "env_steps_per_learner": iterations * per_iter,
                     "torch": torch.__version__, "runtime": runtime, **stats}
    summary["rsl_rl_version"] = rsl_rl_version()
    if "ours" in stats and "rsl_rl" in stats:
        o, r = stats["ours"], stats["rsl_rl"]
        summary["ratio_final_return_ours_over_rsl_rl"] = _ratio(o["final_mean_return"], r["final_mean_return"])
        summary["diff_final_return_ours_minus_rsl_rl"] = o["final_mean_return"] - r["final_mean_return"]
        summary["ratio_steps_per_s_ours_over_rsl_rl"] = _ratio(o["mean_steps_per_s"], r["mean_steps_per_s"])
        summary["ours_learns_at_least_as_well"] = bool(o["final_mean_return"] >= r["final_mean_return"])
        summary["ours_at_least_as_fast"] = bool(o["mean_steps_per_s"] >= r["mean_steps_per_s"])
    if evals:
        summary["eval"] = evals
    if "ours" in evals and "rsl_rl" in evals:
        o, r = evals["ours"], evals["rsl_rl"]
        summary["ratio_eval_step_reward_ours_over_rsl_rl"] = _ratio(o["mean_step_reward"], r["mean_step_reward"])
        summary["diff_eval_step_reward_ours_minus_rsl_rl"] = o["mean_step_reward"] - r["mean_step_reward"]
        summary["ours_evaluates_at_least_as_well"] = bool(o["mean_step_reward"] >= r["mean_step_reward"])
    summary["not_like_for_like"] = mismatches(cfg.ppo)
    summary["hyperparameters"] = {"ppo": {k: v for k, v in to_dict(cfg.ppo).items() if k not in ("model",)},
                                  "model": to_dict(cfg.ppo)["model"], "rsl_rl": rsl_rl_train_cfg(cfg.ppo)}
    if curves:
        png = out / "compare_rsl_rl.png"
        plot(curves, png, f"{summary['env']} env, {cfg.env.num_envs} envs, {iterations * per_iter} env-steps, "
                          f"{summary['device']}")
        summary["plot"] = str(png)
    summary = finite_or_none(summary)
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    brief = {k: v for k, v in summary.items() if k != "hyperparameters"}
    print(json.dumps(brief, indent=2), flush=True)
    return summary


if __name__ == "__main__":
    main()
