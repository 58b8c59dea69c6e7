"""How high the Go2 model can jump, open loop, at each passive joint damping (``env.sim.joint_damping``).

    python experiments/jump_height.py [--damping 2.0 1.0 0.5 0.1] [--device cpu] [--out FILE.json]

One robot on flat ground settles 1.5 s in a deep crouch (thighs 1.5 / 1.7 rad, calves -2.7 rad), then every PD
target jumps far past the extended pose, so each joint's drive sits at its torque limit until the legs straighten.
Prints JSON per damping: the crouched base height, the highest base height of the next 0.8 s and the rise, the
largest upward base speed (take-off) and the largest joint speed. The drive's own kd (0.5) and torque limits stay as
in ``quadwarp.sim.robot.go2()``; MuJoCo does not enforce the joint speed limits (30.1 / 15.7 rad/s), so at a low
damping the joints spin past them. Answers whether a skill (a 0.45 m climb) is out of the model's reach or only
unlearned.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

CROUCH = [0.1, 1.5, -2.7, -0.1, 1.5, -2.7, 0.1, 1.7, -2.7, -0.1, 1.7, -2.7]
EXTENDED = [0.1, 0.6, -0.9, -0.1, 0.6, -0.9, 0.1, 0.8, -0.9, -0.1, 0.8, -0.9]
SETTLE_STEPS = 75
"""Policy steps (0.02 s) in the crouch before the push."""
PUSH_STEPS = 40
"""Policy steps watched after the push."""


def jump(damping: float, device: str = "cpu") -> dict:
    """One open-loop jump at ``damping`` [N*m*s/rad]; heights [m], speeds [m/s, rad/s]."""
    import numpy as np
    import torch

    from quadwarp.sim.world import LocomotionSim, SimConfig
    from quadwarp.terrain.scene import HeightField, Scene

    scene = Scene(HeightField((-3.0, -3.0), 0.1, np.zeros((61, 61), np.float32)))
    sim = LocomotionSim(scene, 1, SimConfig(device=device, boxes_per_world=0, joint_damping=damping))
    dev = sim.torch_device
    crouch, ext = torch.tensor(CROUCH, device=dev), torch.tensor(EXTENDED, device=dev)
    sim.reset_worlds(torch.ones(1, dtype=torch.bool, device=dev), torch.tensor([[0.0, 0.0, 0.2, 0.0]], device=dev),
                     crouch[None])
    sim.substep_targets[:] = crouch
    for _ in range(SETTLE_STEPS):
        sim.step()
    z0 = float(sim.base_pos[0, 2])
    sim.substep_targets[:] = ext + 2.0 * (ext - crouch)  # far past the extended pose: the drives saturate
    z_max, vz_max, qd_max = z0, 0.0, 0.0
    for _ in range(PUSH_STEPS):
        sim.step()
        z_max = max(z_max, float(sim.base_pos[0, 2]))
        vz_max = max(vz_max, float(sim.base_lin_vel_w[0, 2]))
        qd_max = max(qd_max, float(sim.joint_vel[0].abs().max()))
    return {"joint_damping": damping, "crouch_base_z_m": round(z0, 3), "max_base_z_m": round(z_max, 3),
            "rise_m": round(z_max - z0, 3), "takeoff_vz_m_s": round(vz_max, 2),
            "max_joint_speed_rad_s": round(qd_max, 1)}


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--damping", type=float, nargs="+", default=[2.0, 1.0, 0.5, 0.1],
                    help="passive leg-joint dampings to try [N*m*s/rad] (default: 2.0 1.0 0.5 0.1)")
    ap.add_argument("--device", default="cpu", help="Warp device (default: cpu)")
    ap.add_argument("--out", type=Path, default=None, help="also write the JSON here")
    args = ap.parse_args(argv)
    if any(not d >= 0.0 for d in args.damping):
        ap.error(f"--damping values must be >= 0, got {args.damping}")
    rows = []
    for d in args.damping:
        rows.append(jump(d, args.device))
        print(f"jump_height: damping {d}: rise {rows[-1]['rise_m']} m", file=sys.stderr, flush=True)
    result = {"device": args.device, "jumps": rows}
    from quadwarp.fileio import emit_json

    emit_json(result, args.out, indent=1)
    return result


if __name__ == "__main__":
    main()
