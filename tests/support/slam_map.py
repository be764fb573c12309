"""A small SLAM-like ROS map for tests: a walled room inside unknown space, a pillar and some
speckle, at 0.05 m per cell, its YAML without start or target (as gmapping / slam_toolbox /
map_saver write them)."""

from __future__ import annotations

import io
import zipfile
from pathlib import Path

import numpy as np

FREE_S = (-2.5, -1.5)
"""Free points of the room, for --start / --target."""
FREE_T = (2.5, 1.5)
ROOM = (-3.0, -2.0, 3.0, 2.0)
"""The free room (xmin, ymin, xmax, ymax); the pillar stands in its middle."""


def slam_pgm() -> bytes:
    """The map image (PGM): 160 x 120 cells, unknown (205) around a walled room."""
    from PIL import Image

    img = np.full((120, 160), 205, np.uint8)
    img[20:100, 20:140] = 254  # the room: x -3..3 m, y -2..2 m
    img[18:20, 18:142] = img[100:102, 18:142] = 0  # walls
    img[18:102, 18:20] = img[18:102, 140:142] = 0
    img[50:70, 70:90] = 0  # a pillar at the centre
    rng = np.random.default_rng(7)  # a few occupied specks, as a scan leaves them
    rows, cols = rng.integers(25, 95, 12), rng.integers(25, 135, 12)
    img[rows, cols] = 0
    out = io.BytesIO()
    Image.fromarray(img, mode="L").save(out, format="PPM")  # "L" -> binary PGM (P5)
    return out.getvalue()


def slam_yaml(image: str = "lab.pgm", extra: str = "") -> bytes:
    """The map's YAML, as a SLAM tool writes it (no start, no target)."""
    return (f"image: {image}\nresolution: 0.050000\norigin: [-4.000000, -3.000000, 0.000000]\n"
            f"negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n{extra}").encode()


def write_slam_map(directory: Path, stem: str = "lab") -> Path:
    """``directory/stem.yaml`` and ``stem.pgm``; returns the YAML's path."""
    (directory / f"{stem}.pgm").write_bytes(slam_pgm())
    path = directory / f"{stem}.yaml"
    path.write_bytes(slam_yaml(f"{stem}.pgm"))
    return path


def zip_bytes(files: dict[str, bytes]) -> bytes:
    """A zip (deflated) of these members."""
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, data in files.items():
            zf.writestr(name, data)
    return out.getvalue()
