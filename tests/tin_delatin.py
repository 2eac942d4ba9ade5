"""pydelatin (Fogleman's hmm, the reference greedy TIN) on a raw float32 height grid.

Usage: tin_delatin.py HEIGHTS.f32 WIDTH HEIGHT TOLERANCE [TOLERANCE ...]
Prints one JSON line per tolerance: {"tolerance", "triangles", "vertices", "error"}.
"""
import json
import sys

import numpy as np
from pydelatin import Delatin

path, width, height = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
heights = np.fromfile(path, dtype="<f4").reshape(height, width)
for tolerance in map(float, sys.argv[4:]):
    tin = Delatin(heights, max_error=tolerance)
    print(json.dumps({
        "tolerance": tolerance,
        "triangles": int(len(tin.triangles)),
        "vertices": int(len(tin.vertices)),
        "error": float(tin.error),
    }))
