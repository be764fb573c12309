"""Write the shipped ROS map_server example, scenes/warehouse.pgm + scenes/warehouse.yaml.

    python benchmarks/make_rosmap.py

A 6 m x 5 m room at 5 cm per cell (120 x 100 cells): walls two cells thick, three shelves, a
slanted wall (a staircase of cells that the import simplifies into one edge), a round pillar
and an unknown (grey) corner, drawn with the map_server conventions (negate 0: black 0 is
occupied, white 254 free, grey 205 unknown).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

SCENES = Path(__file__).resolve().parent.parent / "scenes"
W, H, RES = 120, 100, 0.05
FREE, OCCUPIED, UNKNOWN = 254, 0, 205

YAML = """\
# A ROS map_server map (antlink reads it: docs/scene-format.md, "ROS maps").
image: warehouse.pgm
resolution: 0.05
origin: [0.0, 0.0, 0.0]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
mode: trinary
# antlink's extra keys (map_server ignores them)
name: warehouse
description: >-
  A 6 m x 5 m room from a ROS map_server occupancy grid (120 x 100 cells of 5 cm):
  three shelves, a slanted wall, a round pillar and an unknown corner (treated as an
  obstacle); the robot has a 0.1 m radius.
start: [0.4, 0.4]
target: [5.6, 3.0]
radius: 0.1
"""


def draw() -> np.ndarray:
    img = np.full((H, W), FREE, dtype=np.uint8)
    img[:2, :] = img[-2:, :] = OCCUPIED
    img[:, :2] = img[:, -2:] = OCCUPIED
    img[2:22, 98:118] = UNKNOWN  # a corner the robot has not seen
    img[20:22, 96:118] = OCCUPIED
    for top in (26, 48, 70):  # shelves
        img[top:top + 8, 14:62] = OCCUPIED
    rows, cols = np.mgrid[0:H, 0:W]
    # a slanted wall from (row 28, col 72) to (row 84, col 92), 3 cells thick
    a, b = np.array([28.0, 72.0]), np.array([84.0, 92.0])
    d = b - a
    t = np.clip(((rows - a[0]) * d[0] + (cols - a[1]) * d[1]) / (d @ d), 0, 1)
    dist = np.hypot(rows - (a[0] + t * d[0]), cols - (a[1] + t * d[1]))
    img[dist <= 1.5] = OCCUPIED
    img[np.hypot(rows - 82, cols - 106) <= 6] = OCCUPIED  # pillar
    return img


def main() -> None:
    Image.fromarray(draw(), mode="L").save(SCENES / "warehouse.pgm")
    (SCENES / "warehouse.yaml").write_text(YAML)
    print(f"wrote {SCENES / 'warehouse.pgm'} and warehouse.yaml")


if __name__ == "__main__":
    main()
