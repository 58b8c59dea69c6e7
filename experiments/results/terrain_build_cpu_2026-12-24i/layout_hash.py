"""Seconds to build each named config's terrain (``curriculum_layout``) and a SHA-256 of its height field, so a
faster generator can be shown to build the same terrain: ``python layout_hash.py climb crawl leap`` (repo root)."""

import hashlib
import sys
import time

import numpy as np

from quadwarp.learn.train import resolve
from quadwarp.terrain.curriculum import curriculum_layout

for name in sys.argv[1:]:
    t = resolve(f"configs/locomotion/{name}.yaml", [], device="cpu").env.terrain
    t0 = time.time()
    scene = curriculum_layout(list(t.kinds), t.rows, t.cols_per_kind, t.tile_size_m, t.resolution, t.seed,
                              border_m=t.border_m, tile_params=t.tile_params)
    heights = np.ascontiguousarray(scene.heightfield.heights)
    print(name, f"{time.time() - t0:.1f}s", heights.shape, hashlib.sha256(heights.tobytes()).hexdigest()[:16],
          len(scene.boxes), "boxes")
