"""Skill specialists and their evaluation: test-lane geometry measured from the scene, the scripted commands and
success rules on hand-made trajectories, the crawl / climb / leap configs (fast); the env's spawn / command API and
``quadwarp eval skills`` end to end on 2 worlds with an untrained checkpoint (slow: builds Newton worlds on "cpu")."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from quadwarp.eval import skills as S
from quadwarp.kernels.reference.columns import column_boundaries
from quadwarp.terrain.generators import PIT_DEPTH_M
from quadwarp.terrain.scene import ObstacleType

CONFIGS = Path(__file__).resolve().parent.parent / "configs" / "locomotion"


def _profile(scene, lane, step=0.005):
    xs = np.arange(0.0, S.LANE_LENGTH_M, step)
    return xs, scene.heightfield.height_at(xs, np.full_like(xs, lane.y))


@pytest.mark.parametrize("h", [0.25, 0.35, 0.45, 0.50])
def test_climb_lane_has_a_block_of_height_h(h):
    scene = S.skill_scene([("climb", h), ("climb-back", h)], seed=3)
    for lane in S.scene_lanes(scene):
        xs, z = _profile(scene, lane)
        top = xs[z > 0.5 * h]  # sides at half height
        assert abs(top.min() - lane.near_x) < 0.01 and abs(top.max() - lane.far_x) < 0.01
        assert abs((top.max() - top.min()) - S.BLOCK_DEPTH_M) < 0.02
        on_top = z[(xs > lane.near_x + 0.05) & (xs < lane.far_x - 0.05)]
        before = z[(xs > lane.near_x - 0.25) & (xs < lane.near_x - 0.05)]
        np.testing.assert_allclose(on_top, h, atol=1e-5)
        np.testing.assert_allclose(before, 0.0, atol=1e-5)
        # the block spans the lane: same top 1.2 m to either side of the centre line
        for dy in (-1.2, 1.2):
            assert abs(scene.heightfield.height_at(0.5 * (lane.near_x + lane.far_x), lane.y + dy) - h) < 1e-5
        # and the ground elsewhere is the seeded noise, within +- ROUGHNESS_M
        assert np.abs(z[xs < lane.near_x - 0.4]).max() <= S.ROUGHNESS_M + 1e-6


@pytest.mark.parametrize("h", [0.25, 0.45])
def test_block_boxes_builds_the_climb_block_as_a_box_between_the_same_sides(h):
    grid = S.skill_scene([("climb", h), ("leap", 0.3), ("climb-back", h)], seed=3)
    boxed = S.skill_scene([("climb", h), ("leap", 0.3), ("climb-back", h)], seed=3, block_boxes=True)
    assert boxed.meta["block_boxes"] and not grid.meta["block_boxes"] and len(grid.boxes) == 0
    assert boxed.meta["lanes"] == grid.meta["lanes"]  # same sides, same built height
    lanes = S.scene_lanes(boxed)
    climb = [ln for ln in lanes if ln.skill != "leap"]
    assert len(boxed.boxes) == len(climb) == 2
    lo, hi = boxed.boxes.aabb()
    for k, lane in enumerate(climb):
        np.testing.assert_allclose([lo[k][0], hi[k][0]], [lane.near_x, lane.far_x], atol=1e-5)
        np.testing.assert_allclose([lo[k][2], hi[k][2]], [0.0, h], atol=1e-5)
        assert hi[k][1] - lo[k][1] > S.LANE_PITCH_M - 0.2 and abs(0.5 * (lo[k][1] + hi[k][1]) - lane.y) < 1e-5
        xs, z = _profile(boxed, lane)  # no block left in the height field: flat under and around the box
        np.testing.assert_allclose(z[(xs > lane.near_x - 0.25) & (xs < lane.far_x + 0.25)], 0.0, atol=1e-6)
    assert int(boxed.boxes.kind[0]) == int(ObstacleType.BLOCK)
    leap = lanes[1]  # the other lanes are as before
    np.testing.assert_array_equal(_profile(boxed, leap)[1], _profile(grid, leap)[1])


@pytest.mark.parametrize("w", [0.20, 0.30, 0.45, 0.50])
def test_leap_lane_has_a_gap_of_width_w(w):
    scene = S.skill_scene([("leap", w), ("leap-stop", w)], seed=1)
    for lane, meta in zip(S.scene_lanes(scene), scene.meta["lanes"]):
        xs, z = _profile(scene, lane)
        pit = xs[z < -0.5 * PIT_DEPTH_M]
        width = pit.max() - pit.min()
        assert abs(width - w) < 0.011, (w, width)
        assert abs(meta["gap_width_m"] - w) < 1e-6 and abs(lane.far_x - lane.near_x - w) < 1e-6
        assert float(z.min()) == pytest.approx(-PIT_DEPTH_M)
        np.testing.assert_allclose(z[(xs > lane.far_x + 0.05) & (xs < lane.far_x + 0.25)], 0.0, atol=1e-6)
        assert not len(scene.boxes)


@pytest.mark.parametrize("c", [0.35, 0.25, 0.20, 0.18])
def test_crawl_lane_has_an_overhang_with_clearance_c(c):
    scene = S.skill_scene([("crawl", c), ("leap", 0.3)], seed=2)
    lane = S.scene_lanes(scene)[0]
    b = scene.boxes
    assert len(b) == 1 and b.kind[0] == ObstacleType.OVERHANG
    lo, hi = b.aabb()
    assert lo[0, 2] == pytest.approx(c, abs=1e-6)
    assert lo[0, 0] == pytest.approx(lane.near_x, abs=1e-5) and hi[0, 0] == pytest.approx(lane.far_x, abs=1e-5)
    for x in np.linspace(lane.near_x + 0.05, lane.far_x - 0.05, 5):
        for dy in (-1.0, 0.0, 1.0):  # ground, slab bottom, slab top under the whole slab
            ground, bottom, top = column_boundaries(scene, x, lane.y + dy)
            assert ground == pytest.approx(0.0, abs=1e-6) and bottom - ground == pytest.approx(c, abs=1e-5)
            assert top - bottom == pytest.approx(S.SLAB_THICKNESS_M, abs=1e-5)
    assert len(column_boundaries(scene, lane.near_x - 0.2, lane.y)) == 1  # open ground before it
    assert len(column_boundaries(scene, lane.far_x + 0.2, lane.y)) == 1


def test_scene_is_seeded_and_lanes_do_not_see_each_other():
    lanes = [("climb", 0.5), ("crawl", 0.2), ("leap", 0.5)]
    a, b, c = S.skill_scene(lanes, seed=0), S.skill_scene(lanes, seed=0), S.skill_scene(lanes, seed=1)
    np.testing.assert_array_equal(a.heightfield.heights, b.heightfield.heights)
    assert not np.array_equal(a.heightfield.heights, c.heightfield.heights)
    ys = [ln.y for ln in S.scene_lanes(a)]
    assert np.diff(ys).min() >= 3.0  # a 1 m wide map (+-0.5 m) never reaches the neighbour's centre region
    with pytest.raises(ValueError, match="unknown skill"):
        S.skill_scene([("swim", 1.0)])
    assert S.skill_list("all") == list(S.SKILLS) and S.skill_list("leap") == ["leap"]


def _script(skill, trials=1, limit=4.0):
    scene = S.skill_scene([(skill, 0.4)])
    lanes = S.scene_lanes(scene)
    return lanes[0], S.ScriptedCommands(lanes, np.zeros(trials, int), 1.0, limit, 0.02, torch.device("cpu"))


def test_scripted_commands_and_success_rules():
    lane, s = _script("leap", trials=3)
    pos = torch.tensor([[lane.near_x - 1.0, lane.y, 0.3]] * 3)
    assert torch.equal(s.command(pos[:, 0]), torch.ones(3))
    pos[0, 0] = lane.far_x + S.CROSS_MARGIN_M + 0.01  # world 0 crossed
    term = torch.tensor([False, True, False])  # world 1 fell
    s.update(pos, term, torch.zeros(3, dtype=torch.bool))
    assert s.success.tolist() == [True, False, False] and s.failed.tolist() == [False, True, False]
    assert s.reason[1] == "terminated" and s.time_s[0] == pytest.approx(0.02)
    _, named = _script("leap", trials=3)  # with the env's causes, the failure says which condition ended it
    named.update(pos, term, torch.zeros(3, dtype=torch.bool), causes=lambda ws: ["thigh contact"] * len(ws))
    assert named.reason[1] == "terminated (thigh contact)" and named.reason[2] == ""
    assert s.command(pos[:, 0]).tolist() == [0.0, 0.0, 1.0]  # finished worlds stand
    # furthest x while live: world 0 stopped at its crossing, world 1 where it fell; neither counts later moves
    pos2 = pos.clone()
    pos2[:, 0] += 0.5  # world 2 walks on, still short of the gap
    s.update(pos2, torch.zeros(3, dtype=torch.bool), torch.zeros(3, dtype=torch.bool))
    assert s.max_x.tolist() == pytest.approx([float(pos[0, 0]), float(pos[1, 0]), float(pos2[2, 0])])
    # a later termination does not undo a success; world 2 times out
    for _ in range(300):
        s.update(pos, torch.ones(3, dtype=torch.bool), torch.zeros(3, dtype=torch.bool))
    assert s.success.tolist() == [True, False, False] and bool(s.done.all()) and s.reason[2] == "terminated"
    lane, s = _script("leap", limit=0.1)
    for _ in range(5):
        s.update(torch.tensor([[lane.near_x - 1.0, lane.y, 0.3]]), torch.zeros(1, dtype=torch.bool),
                 torch.zeros(1, dtype=torch.bool))
    assert s.failed.item() and s.reason[0] == "timeout"
    lane, s = _script("climb")
    s.update(torch.tensor([[lane.far_x + 0.5, lane.y + 1.5, 0.3]]), torch.zeros(1, dtype=torch.bool),
             torch.zeros(1, dtype=torch.bool))
    assert s.failed.item() and s.reason[0] == "left_lane"


def test_wilson_interval_brackets_the_rate():
    lo, hi = S.wilson_interval(87, 100)
    assert lo == pytest.approx(0.790, abs=2e-3) and hi == pytest.approx(0.922, abs=2e-3)
    assert S.wilson_interval(0, 100)[0] == 0.0 and 0.03 < S.wilson_interval(0, 100)[1] < 0.04
    assert S.wilson_interval(100, 100)[1] == pytest.approx(1.0) and S.wilson_interval(100, 100)[0] > 0.96
    assert S.wilson_interval(0, 0) == (0.0, 1.0)
    assert S.wilson_interval(5, 10)[1] - S.wilson_interval(5, 10)[0] > S.wilson_interval(50, 100)[1] - 0.5 > 0


def test_factor_split_names_the_half_the_failures_share():
    success = np.array([False, False, True, True, True, True])
    friction = np.array([0.3, 0.4, 0.5, 1.2, 1.5, 1.7])  # the two failures drew the lowest friction
    f = S.factor_split(success, friction)
    assert f == {"split": 0.85, "low": pytest.approx(1 / 3, abs=1e-3), "high": 1.0, "n_low": 3, "n_high": 3}
    ties = S.factor_split(success, np.zeros(6))  # one value (a latency of 0 for all): one half, the other empty
    assert (ties["low"], ties["high"], ties["n_low"]) == (pytest.approx(4 / 6, abs=1e-3), None, 6)
    entry = {"param_name": "gap_width_m", "results": [{"param": 0.45, "by_factor": {"friction": f,
                                                                                    "map_latency_s": ties}}]}
    lines = S.factor_table(entry)
    assert lines[2] == "| gap_width_m | friction | map_latency_s |" and lines[4] == "| 0.45 | 0.33 / 1.00 | 0.67 / - |"
    assert S.factor_table({"param_name": "w", "results": [{"param": 0.2, "by_factor": {}}]}) == []


def test_a_diverged_world_fails_and_its_position_is_ignored():
    lane, s = _script("leap", trials=2)
    no = torch.zeros(2, dtype=torch.bool)
    start = torch.tensor([[lane.near_x - 1.0, lane.y, 0.3]] * 2)
    s.update(start, no, no)
    away = start.clone()
    away[:, 0] = 1e9  # both far past the gap in one step: world 1's physics ran away (the env truncates it)
    s.update(away, no, torch.tensor([False, True]), diverged=torch.tensor([False, True]))
    assert s.success.tolist() == [True, False] and s.reason[1] == "diverged"
    assert float(s.max_x[1]) == pytest.approx(float(start[1, 0]))


def test_leap_stop_stands_at_the_edge_then_goes():
    lane, s = _script("leap-stop")
    far = torch.tensor([lane.near_x - 1.0])
    edge = torch.tensor([lane.near_x - S.STOP_EDGE_M + 0.05])
    assert s.command(far).item() == 1.0
    stops = [s.command(edge).item() for _ in range(int(S.STOP_TIME_S / 0.02) + 5)]
    assert stops[:50] == [0.0] * 50 and stops[-1] == 1.0
    assert int(s.limit_steps[0]) == round((4.0 + S.STOP_TIME_S) / 0.02)


def test_climb_back_walks_back_after_crossing():
    no = torch.zeros(1, dtype=torch.bool)
    lane, s = _script("climb-back")
    x = lane.far_x + S.CROSS_MARGIN_M + 0.1
    s.update(torch.tensor([[x, lane.y, 0.3]]), no, no)
    assert s.crossed.item() and not s.success.item()
    assert s.command(torch.tensor([x])).item() < 0  # backwards now
    n = round(S.BACK_TIME_S / 0.02)
    for k in range(n):
        x -= 1.5 / n
        s.update(torch.tensor([[x, lane.y, 0.3]]), no, no)
    assert s.success.item()
    # how far it walked back: the crossing step is the phase's first, so its last step is the loop's next-to-last
    assert float(s.cross_x - s.min_back_x) == pytest.approx(1.5 * (n - 1) / n, abs=1e-4)
    lane, s = _script("climb-back")  # crossed, but stood still afterwards
    for _ in range(n + 2):
        s.update(torch.tensor([[lane.far_x + 0.5, lane.y, 0.3]]), no, no)
    assert s.failed.item() and s.reason[0] == "did_not_walk_back"
    assert float(s.cross_x - s.min_back_x) == 0.0
    lane, s = _script("climb-back")  # not crossed: no backward phase, nothing walked back
    s.update(torch.tensor([[lane.near_x - 1.0, lane.y, 0.3]]), no, no)
    assert not s.crossed.item() and s.min_back_x.item() == float("inf")


def test_back_summary_and_table():
    assert S.back_summary(np.array([0.5, 1.1])) == {"crossed": 2, "mean_back_m": 0.8}
    assert S.back_summary(np.zeros(0)) == {"crossed": 0, "mean_back_m": None}
    entry = {"param_name": "block_height_m", "results": [{"param": 0.25, "trials": 4, "crossed": 2,
                                                           "mean_back_m": 0.8},
                                                          {"param": 0.5, "trials": 4, "crossed": 0,
                                                           "mean_back_m": None}]}
    lines = S.back_table(entry)
    assert lines[2] == "| block_height_m | crossed | walked back [m] |"
    assert lines[4:6] == ["| 0.25 | 2/4 | 0.80 |", "| 0.50 | 0/4 | - |"]
    assert S.back_table({"param_name": "gap_width_m", "results": [{"param": 0.3, "trials": 2}]}) == []


@pytest.mark.parametrize("name, kinds", [("crawl", ("boxes_crawl",)), ("climb", ("enclosure", "boxes_climb")),
                                         ("leap", ("gap",))])
def test_skill_yaml_loads_with_its_terrain(name, kinds):
    from quadwarp.envs import rewards as R
    from quadwarp.learn.train import resolve
    from quadwarp.terrain.curriculum import curriculum_layout

    cfg = resolve(CONFIGS / f"{name}.yaml", ["env.num_envs=2"], device="cpu")
    assert cfg.env.terrain.kinds == kinds and cfg.ppo.experiment_name == name and cfg.env.num_envs == 2
    assert cfg.env.commands.direction_aware and cfg.env.domain_rand.enabled
    assert cfg.env.domain_rand.friction == (0.25, 1.75) and cfg.env.domain_rand.map_latency_s == (0.06, 0.12)
    assert cfg.env.rewards.track_lin_vel_xy.weight > 0 and set(cfg.env.rewards.terms()) <= set(R.REWARDS)
    lo, hi = cfg.env.commands.lin_vel_x
    assert hi >= -lo > 0  # forward at least as fast as backward, and some backward commands
    # the curriculum rows make the skill harder: first row easy, last row the paper's Table III mark or beyond
    t = curriculum_layout(list(kinds), 3, 1, tile_size_m=4.0, seed=0,
                          tile_params=cfg.env.terrain.tile_params).meta["tiles"]["tile_meta"]
    first, last = t[0], t[-len(kinds):]
    if name == "crawl":
        assert first["clearance_m"] == pytest.approx(0.40) and last[0]["clearance_m"] == pytest.approx(0.18)
        assert cfg.env.rewards.base_height.weight == 0.0
    elif name == "climb":
        assert max(m.get("block_height_m", m.get("wall_height_m")) for m in last) >= 0.45
        assert first.get("wall_height_m", first.get("block_height_m")) <= 0.1 + 1e-6
        assert -lo >= 0.75 * 0.9  # Climb-Back's command (-0.75 x the 0.9 m/s forward speed) is trained
    else:
        assert first["gap_width_m"] <= 0.1 + 1e-6 and last[0]["gap_row_width_m"] >= 0.5


def test_eval_config_always_terminates_on_the_trunk():
    """A specialist trained without contact terminations is still failed for a trunk contact; the training config's
    own terminating groups stay."""
    cfg = S.eval_config(CONFIGS / "climb.yaml", 3, "cpu", 7, False, ["env.terminations.contact_groups=[]"])
    assert cfg.env.terminations.contact_groups == ("trunk",)
    assert cfg.env.num_envs == 3 and cfg.env.seed == 7 and not cfg.env.domain_rand.enabled
    assert S.eval_config(CONFIGS / "crawl.yaml", 3, "cpu", 0).env.terminations.contact_groups == ("trunk", "thigh")
    # Table I's uniform friction, whatever the training drew
    cfg = S.eval_config(CONFIGS / "leap.yaml", 3, "cpu", 0, True, ["env.domain_rand.friction=[0.3,0.9]"])
    assert not cfg.env.domain_rand.friction_log_uniform and cfg.env.domain_rand.friction == (0.3, 0.9)
    # eval rows asks what the training sees: no contact added
    assert S.eval_config(CONFIGS / "climb.yaml", None, "cpu", 0, False, ["env.terminations.contact_groups=[]"],
                         always_terminating=()).env.terminations.contact_groups == ()
    # the --contacts-allowed diagnosis: no contact ends a trial, not even the trunk's or the config's own
    assert S.eval_config(CONFIGS / "crawl.yaml", 3, "cpu", 0, contacts_fail=False).env.terminations.contact_groups == ()


def test_resolve_checkpoint_finds_the_config_of_a_run_or_a_kept_folder(tmp_path):
    run = tmp_path / "run"
    (run / "checkpoints").mkdir(parents=True)
    for f in ("checkpoints/latest.pt", "checkpoints/policy.pt", "config.yaml"):
        (run / f).write_text("x")
    assert S.resolve_checkpoint(run) == (run / "checkpoints" / "latest.pt", run / "config.yaml")
    assert S.resolve_checkpoint(run / "checkpoints" / "policy.pt")[1] == run / "config.yaml"
    kept = tmp_path / "checkpoints" / "leap"  # quadwarp.learn.keep: policy.pt and config.yaml side by side
    kept.mkdir(parents=True)
    (kept / "policy.pt").write_text("x")
    with pytest.raises(FileNotFoundError, match="no config.yaml for .*--config"):  # not the default env's numbers
        S.resolve_checkpoint(kept / "policy.pt")
    (tmp_path / "climb.yaml").write_text("x")
    assert S.resolve_checkpoint(kept / "policy.pt", tmp_path / "climb.yaml") == (kept / "policy.pt",
                                                                                   tmp_path / "climb.yaml")
    with pytest.raises(FileNotFoundError, match="config: no file"):
        S.resolve_checkpoint(kept / "policy.pt", tmp_path / "nope.yaml")
    (kept / "config.yaml").write_text("x")
    assert S.resolve_checkpoint(kept / "policy.pt") == (kept / "policy.pt", kept / "config.yaml")
    with pytest.raises(FileNotFoundError):
        S.resolve_checkpoint(tmp_path / "missing.pt")


def test_eval_cli_parses():
    from quadwarp.cli import build_parser

    args = build_parser().parse_args(["eval", "skills", "runs/x", "--skill", "leap-stop", "--trials", "3"])
    assert (args.command, args.eval_command, args.path, args.skill, args.trials) == ("eval", "skills", "runs/x",
                                                                                     "leap-stop", 3)
    assert not args.contacts_allowed
    assert build_parser().parse_args(["eval", "skills", "runs/x", "--contacts-allowed"]).contacts_allowed
    assert not args.block_boxes and build_parser().parse_args(["eval", "skills", "x", "--block-boxes"]).block_boxes
    assert args.resolution is None
    assert build_parser().parse_args(["eval", "skills", "x", "--resolution", "0.1"]).resolution == 0.1
    assert not args.sample_actions
    assert build_parser().parse_args(["eval", "skills", "x", "--sample-actions"]).sample_actions
    assert args.action_std is None
    sampled = build_parser().parse_args(["eval", "skills", "x", "--sample-actions", "--action-std", "0.3"])
    assert sampled.action_std == 0.3
    from quadwarp.cli import main

    with pytest.raises(SystemExit):  # --action-std without --sample-actions
        main(["eval", "skills", "x", "--action-std", "0.3"])
    with pytest.raises(SystemExit):
        build_parser().parse_args(["eval", "skills", "runs/x", "--skill", "swim"])


# ----------------------------------------------------------------------------------------------- Newton (slow)
@pytest.mark.slow
def test_env_spawn_poses_set_commands_and_eval_end_to_end(tmp_path, capsys):
    """One 2-world env on a leap / climb test scene: fixed spawns and outside commands; an untrained checkpoint
    saved from it, then ``quadwarp eval skills`` on that run folder (its own 2-world env)."""
    import warp as wp

    from quadwarp.cli import main
    from quadwarp.envs.locomotion import LocomotionEnv
    from quadwarp.learn.ppo import PPOConfig, PPOTrainer
    from quadwarp.learn.train import TrainConfig, resolve

    scene = S.skill_scene([("leap", 0.4), ("climb", 0.3)])
    lanes = S.scene_lanes(scene)
    cfg = resolve(CONFIGS / "leap.yaml", ["env.num_envs=2", "env.domain_rand.enabled=false"], device="cpu")
    spawn = np.array([[2.0, lanes[0].y, 0.1], [2.5, lanes[1].y, -0.2]])
    env = LocomotionEnv(cfg.env, scene=scene, spawn_poses=spawn)
    env.set_commands(torch.tensor([[0.9, 0.0], [0.5, 0.1]]), torch.tensor([0.0, 0.3]))
    td = env.reset()
    torch.testing.assert_close(env.base_pos_w[:, :2], torch.as_tensor(spawn[:, :2], dtype=torch.float32))
    torch.testing.assert_close(env.base_yaw, torch.tensor([0.1, -0.2]), atol=1e-4, rtol=0)
    assert env.commands_override
    for _ in range(3):
        td = env.step(td.set("action", torch.zeros(2, 12)))["next"]
    torch.testing.assert_close(env.commands[:, :2], torch.tensor([[0.9, 0.0], [0.5, 0.1]]))  # not resampled
    assert (env.commands[:, 2] * env.heading_error <= 0).all()  # yaw rate towards the target heading
    env.reset()
    torch.testing.assert_close(env.base_pos_w[:, :2], torch.as_tensor(spawn[:, :2], dtype=torch.float32))

    run = tmp_path / "run"
    trainer = PPOTrainer(env, PPOConfig(device="cpu", tensorboard=False), run_dir=run,
                         save_config_obj=TrainConfig(env=cfg.env, ppo=PPOConfig(device="cpu")))
    trainer.save()
    out = tmp_path / "report"
    assert main(["eval", "skills", str(run), "env.sim.joint_damping=2.0", "--skill", "leap", "--trials", "1", "--params", "0.2", "0.45",
                 "--time-limit", "0.3", "--device", "cpu", "--out", str(out), "--record", str(tmp_path / "e.npz")]) == 0
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert result["worlds"] == 2 and list(result["skills"]) == ["leap"]
    assert result["iteration"] == trainer.iteration  # the report names what it evaluated
    assert result["config"] == str(run / "config.yaml")  # the env it ran in: the run's
    head = f"checkpoint `{run / 'checkpoints' / 'latest.pt'}` (iteration {trainer.iteration}) in `{result['config']}`,"
    assert head in (out / "skills.md").read_text()
    rows = result["skills"]["leap"]["results"]
    assert [r["param"] for r in rows] == [0.2, 0.45] and all(r["trials"] == 1 for r in rows)
    assert all(0.0 <= r["success_rate"] <= 1.0 for r in rows)
    assert all(r["ci95"][0] <= r["success_rate"] <= r["ci95"][1] for r in rows)
    # 0.3 s from SPAWN_GAP_M before the gap: no trial reaches it, and the reach says so
    assert all(-S.SPAWN_GAP_M - 0.1 < r["mean_reach_m"] < 0.0 for r in rows)
    f = rows[1]["at_failure"]  # the timed-out trial's last step: short of the gap, standing, level
    assert f["failed"] == 1 and -S.SPAWN_GAP_M - 0.1 < f["base_x_m"] < 0.0 and 0.15 < f["base_height_m"] < 0.45
    assert abs(f["pitch_deg"]) < 20.0 and f["front_foot_x_m"] > f["base_x_m"]
    assert "State of the failed trials" in (out / "skills.md").read_text()
    assert "compare evaluations made with the same --skill and --params only" in (out / "skills.md").read_text()
    effort = rows[1]["at_obstacle"]  # 0.3 s: never within NEAR_M of the gap
    assert effort["steps_per_trial"] == 0.0 and set(effort["action_at_clip"].values()) == {0.0}
    assert {p.name for p in out.iterdir()} == {"skills.json", "skills.md", "skills.png"}
    assert "| 0.45 |" in (out / "skills.md").read_text()
    assert result["contacts_fail"] and "Diagnosis" not in (out / "skills.md").read_text()
    assert result["overrides"] == ["env.sim.joint_damping=2.0"]  # the report names what the run changed
    assert "config overrides: `env.sim.joint_damping=2.0`" in (out / "skills.md").read_text()
    S.write_report({**result, "contacts_fail": False}, tmp_path / "diag")  # --contacts-allowed says so
    assert "Diagnosis, not the protocol (`--contacts-allowed`)" in (tmp_path / "diag" / "skills.md").read_text()
    assert not result["block_boxes"]
    S.write_report({**result, "block_boxes": True}, tmp_path / "boxes")  # --block-boxes says so
    assert "Block as a box (`--block-boxes`, the climb mark's test)" in (tmp_path / "boxes" / "skills.md").read_text()
    assert result["resolution_m"] == S.RESOLUTION_M and "`--resolution`" not in (out / "skills.md").read_text()
    S.write_report({**result, "resolution_m": 0.1}, tmp_path / "coarse")  # --resolution says so
    assert "sampled every 0.1 m, not 0.05 m" in (tmp_path / "coarse" / "skills.md").read_text()
    assert not result["sample_actions"] and "`--sample-actions`" not in (out / "skills.md").read_text()
    S.write_report({**result, "sample_actions": True}, tmp_path / "sampled")  # --sample-actions says so
    assert "Diagnosis, not the protocol (`--sample-actions`)" in (tmp_path / "sampled" / "skills.md").read_text()
    S.write_report({**result, "sample_actions": True, "action_std": 0.3}, tmp_path / "std")  # and --action-std
    assert "its std set to 0.3 (`--action-std`)" in (tmp_path / "std" / "skills.md").read_text()
    assert result["host"]["packages"]["warp-lang"] == wp.config.version and result["host"]["card"] is None
    assert f"warp-lang {wp.config.version}" in (out / "skills.md").read_text()
    assert (out / "skills.png").read_bytes()[:4] == b"\x89PNG"
    from quadwarp.recording import load_recording

    rec = load_recording(result["recording"])
    assert rec.num_robots == 2 and rec.num_steps == result["policy_steps"] and rec.load_scene() is not None


@pytest.mark.slow
def test_sample_actions_draws_seeded_noise_around_the_mean(tmp_path):
    """``sample_actions``: the actions differ from the deterministic run's (the policy's mean), the same seed draws
    the same ones, and ``action_std`` sets their spread."""
    from quadwarp.envs.locomotion import LocomotionEnv
    from quadwarp.learn.ppo import PPOConfig, PPOTrainer
    from quadwarp.learn.train import TrainConfig, resolve

    cfg = resolve(CONFIGS / "leap.yaml", ["env.num_envs=2", "env.domain_rand.enabled=false"], device="cpu")
    env = LocomotionEnv(cfg.env, scene=S.skill_scene([("leap", 0.3)]), spawn_poses=np.array([[2.0, 0.0, 0.0]] * 2))
    run = tmp_path / "run"
    PPOTrainer(env, PPOConfig(device="cpu", tensorboard=False), run_dir=run,
               save_config_obj=TrainConfig(env=cfg.env, ppo=PPOConfig(device="cpu"))).save()

    def actions(sample, std=None):
        seen = []
        result = S.evaluate_skills(run, ["leap"], trials=2, device="cpu", seed=0, time_limit_s=0.1,
                                   params={"leap": [0.3]}, domain_rand=False, sample_actions=sample, action_std=std,
                                   on_step=lambda e, _: seen.append(e.actions.clone()))
        assert result["sample_actions"] is sample and result["action_std"] == std
        return torch.stack(seen)

    mean, drawn = actions(False), actions(True)
    assert mean.shape == drawn.shape and mean.shape[0] >= 3
    assert (drawn - mean).abs().mean() > 0.1  # an untrained policy's std is 1
    torch.testing.assert_close(actions(True), drawn)  # seeded
    near = actions(True, std=1e-3)  # --action-std: the same mean (the same first observation), a small noise
    assert (near[0] - mean[0]).abs().max() < 0.01 and (near[0] - mean[0]).abs().max() > 0.0
    with pytest.raises(ValueError, match="needs sample_actions"):
        S.evaluate_skills(run, ["leap"], trials=1, device="cpu", action_std=0.3)
