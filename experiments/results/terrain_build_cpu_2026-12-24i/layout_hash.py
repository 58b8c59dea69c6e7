"""Seconds to build each named config's terrain (``curriculum_layout``) and a SHA-256 of its height field, so a
faster generator can be shown to build the same terrain: ``python layout_hash.py climb crawl leap`` (repo root)."""

import hashlib
import sys
import time

import numpy as np

from quadwarp.learn.train import resolve

for name in sys.argv[1:]:
    t = resolve(f"configs/locomotion/{name}.yaml", [], device="cpu").env.terrain
    t0 = time.time()
    scene = t.layout()
    heights = np.ascontiguousarray(scene.heightfield.heights)
    print(name, f"{time.time() - t0:.1f}s", heights.shape, hashlib.sha256(heights.tobytes()).hexdigest()[:16],
          len(scene.boxes), "boxes")
