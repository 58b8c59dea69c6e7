"""Seconds to build the climb env of N robots on the CPU (``LocomotionEnv`` alone, CUDA graphs off), with the 40
most expensive calls by cumulative time: ``python env_build.py 4096`` (repo root; Warp's kernel cache warm)."""

import cProfile
import pstats
import sys
import time

from quadwarp.envs.locomotion import LocomotionEnv
from quadwarp.learn.train import resolve

cfg = resolve("configs/locomotion/climb.yaml", [], num_envs=int(sys.argv[1]), device="cpu")
cfg.env.sim.cuda_graph = False
profile = cProfile.Profile()
t0 = time.time()
profile.enable()
env = LocomotionEnv(cfg.env)
profile.disable()
print("env build", round(time.time() - t0, 1), "s", flush=True)
pstats.Stats(profile).sort_stats("cumulative").print_stats(40)
