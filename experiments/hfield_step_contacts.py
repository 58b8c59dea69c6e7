"""Contacts of the Go2's collision shapes with a step's face, in MuJoCo Warp against MuJoCo C: the climb block of
``quadwarp eval skills`` as a height field (rising across one sample) and as a box (``--block-boxes``).

    python experiments/hfield_step_contacts.py [--poses 100] [--height 0.45] [--sample 0.05] [--seed 0]
        [--shapes foot calf thigh hip] [--device cpu] [--out FILE.json]

Each shape (FL's, from ``quadwarp/assets/go2/go2.xml``) is placed in ``--poses`` random poses near the face (its
centre 1-5 cm before the face at a random height, a random orientation), the same poses on both terrains; for each
pose, the deepest contact MuJoCo C finds (``mj_forward``) and the deepest MuJoCo Warp finds (``mujoco_warp.forward``
on the same model and state). Prints JSON: per terrain and shape, how many poses Warp's deepest contact is over
``BAD_M`` deeper than C's, and the deepest of each; the same for the poses C finds touching at most ``BAD_M`` deep
(``shallow_*``: what a robot meets when its leg brushes the face). A contact far deeper than the shapes overlap is
an impulse that throws the robot: ``experiments/trial_diagnosis.py``'s ``deep_pairs`` shows where the trials met one.

The cause (mujoco-warp 3.17 and 4.2): where GJK's or EPA's answer lies on a height-field prism's side,
``mujoco_warp/_src/collision_gjk.py`` (``_inflate``'s ``is_side`` branch and EPA's "correct witness points for hfield
geoms") makes it a vertical contact from the shape's lowest point up to the prism's top triangle, so a leg against a
step's face is pushed up by as much as the step's height.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))
GO2 = REPO / "quadwarp" / "assets" / "go2" / "go2.xml"
SHAPES = {"foot": "FL_foot", "calf": "FL_calf_shape", "thigh": "FL_thigh_shape", "hip": "FL_hip_shape"}
BAD_M = 0.02
"""Warp's deepest contact this much deeper [m] than C's counts as a wrong one."""


def shape_geom(mj, name: str) -> str:
    """The MJCF of the Go2 geom ``name`` centred at its body's origin (its type and size; capsules along z)."""
    g = mj.MjModel.from_xml_path(str(GO2)).geom(name)
    kind = mj.mjtGeom(int(g.type[0])).name.removeprefix("mjGEOM_").lower()
    s = g.size
    size = {"sphere": f"{s[0]}", "capsule": f"{s[0]} {s[1]}", "cylinder": f"{s[0]} {s[1]}",
            "box": f"{s[0]} {s[1]} {s[2]}"}.get(kind)
    if size is None:
        raise ValueError(f"{name}: a {kind} geom (sphere, capsule, cylinder or box expected)")
    return f'<geom type="{kind}" size="{size}"/>'


def step_model(mj, terrain: str, geom: str, height: float, sample: float):
    """A model with the step (its face rising from x=0 to x=``sample`` as a height field, or a box whose face is at
    x=``sample``/2) and one free body holding ``geom``."""
    if terrain == "hfield":
        ncol = int(round(2.0 / sample)) + 1
        scene = (f'<asset><hfield name="h" nrow="3" ncol="{ncol}" size="1 {sample} {height} 0.5"/></asset>'
                 f'<worldbody><geom type="hfield" hfield="h"/>')
    elif terrain == "box":
        scene = f'<worldbody><geom type="box" pos="{0.5 + sample / 2} 0 {height / 2}" size="0.5 0.5 {height / 2}"/>'
    else:
        raise ValueError(f"terrain: 'hfield' or 'box', got {terrain!r}")
    m = mj.MjModel.from_xml_string(f"<mujoco>{scene}<body><freejoint/>{geom}</body></worldbody></mujoco>")
    if terrain == "hfield":  # 0 up to x=0, the full height from x=sample on (x = -1 + j * sample)
        data = np.zeros((3, ncol))
        data[:, int(round(1.0 / sample)) + 1:] = 1.0
        m.hfield_data[:] = data.ravel()
    return m


def random_poses(n: int, height: float, sample: float, seed: int) -> np.ndarray:
    """(n, 7) free-joint poses: the centre 1-5 cm before the face at a height in 0.2-0.9 of the step, any rotation."""
    rng = np.random.default_rng(seed)
    z = rng.uniform(0.2, 0.9, n) * height
    x = z / height * sample - rng.uniform(0.01, 0.05, n)
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return np.column_stack([x, np.zeros(n), z, q])


def deepest(dists) -> float:
    """The deepest (most negative) contact distance, 0 for none."""
    return float(min(dists, default=0.0))


def compare(m, poses: np.ndarray, device: str) -> dict:
    """MuJoCo C's and MuJoCo Warp's deepest contact for each pose of ``m``'s free body."""
    import mujoco as mj
    import mujoco_warp as mjw
    import warp as wp

    d = mj.MjData(m)
    c, w = [], []
    with wp.ScopedDevice(device):
        mw, dw = mjw.put_model(m), mjw.put_data(m, d, nconmax=64, njmax=256)
        for q in poses:
            d.qpos[:] = q
            mj.mj_forward(m, d)
            c.append(deepest(d.contact.dist[:d.ncon]))
            dw.qpos.assign(q[None].astype(np.float32))
            mjw.forward(mw, dw)
            n = int(dw.nacon.numpy()[0])
            w.append(deepest(dw.contact.dist.numpy()[:n]))
    c, w = np.array(c), np.array(w)
    shallow = (c < 0.0) & (c > -BAD_M)  # touching, at most BAD_M deep in MuJoCo C: a contact the solver meets
    return {"poses": len(poses), "warp_deeper": int((w < c - BAD_M).sum()), "c_deepest_m": round(float(c.min()), 4),
            "warp_deepest_m": round(float(w.min()), 4), "shallow_poses": int(shallow.sum()),
            "shallow_warp_deeper": int((shallow & (w < c - BAD_M)).sum()),
            "shallow_warp_deepest_m": round(float(w[shallow].min()), 4) if shallow.any() else None}


def main(argv: list[str] | None = None) -> dict:
    from importlib.metadata import version

    import mujoco as mj
    import warp as wp

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--poses", type=int, default=100)
    ap.add_argument("--height", type=float, default=0.45, help="the step's height [m] (default: 0.45)")
    ap.add_argument("--sample", type=float, default=0.05, help="the height field's sample [m] (default: 0.05)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--shapes", nargs="+", default=list(SHAPES), choices=list(SHAPES))
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--out", default=None, help="also write the JSON here")
    args = ap.parse_args(argv)
    if args.poses < 1 or not 0 < args.sample <= 0.5 or args.height <= 0:
        ap.error("--poses must be at least 1, --sample in (0, 0.5] and --height positive")
    wp.config.quiet = True
    poses = random_poses(args.poses, args.height, args.sample, args.seed)
    out = {"height_m": args.height, "sample_m": args.sample, "seed": args.seed, "bad_m": BAD_M,
           "mujoco": mj.__version__, "mujoco_warp": version("mujoco-warp"), "device": args.device,
           "terrains": {}}
    geoms = {s: shape_geom(mj, SHAPES[s]) for s in args.shapes}
    for terrain in ("hfield", "box"):
        res = out["terrains"][terrain] = {}
        for s, geom in geoms.items():
            res[s] = compare(step_model(mj, terrain, geom, args.height, args.sample), poses, args.device)
            print(f"[{terrain}] {s}: {json.dumps(res[s])}", file=sys.stderr, flush=True)
    from quadwarp.fileio import emit_json

    emit_json(out, args.out, indent=1)
    return out


if __name__ == "__main__":
    main()
