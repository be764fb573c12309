"""ROS maps in the viewer: a map uploaded as one zip or as its YAML and image one after the
other, and S and T placed on free ground when a map has none (``antlink serve map.yaml``,
an upload). No viser here: ``antlink serve`` loads its scene with it before importing viser.

An uploaded map is read by the same loader as a file (:func:`planner.formats.load.load_scene`) from
a private temporary directory holding only the uploaded files. The YAML's ``image:`` is
resolved inside that bundle only: an absolute name or one with ``..`` is refused before the
loader runs, and so is a name that is not one of the uploaded files, so an upload can never
make the server open a file of its own disk. A zip is checked before anything is extracted:
at most :data:`MAX_ZIP_MEMBERS` files, member names relative and without ``..``, the sizes
it declares and the bytes it really inflates to both within the caller's byte limit.

Default S and T (a map without ``start``/``target``): the map's free cells (as map_server
classifies them) that are more than a margin from every blocked cell and the border (2 % of
the field's longer side, less if no cell is left, always more than the robot radius); in the
largest connected piece of those, the two cell centres farthest apart (two farthest-point
sweeps from its top-left cell), S the left one. Deterministic: the same map gives the same S
and T, both in one connected piece of free ground with the margin's clearance, so a route
exists. A free room enclosed by walls counts (the loader keeps the room of S and T open).
"""

from __future__ import annotations

import io
import math
import posixpath
import re
import tempfile
import zipfile
import zlib
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from planner.formats.load import load_scene
from planner.formats.outlines import blocked_runs as _runs
from planner.formats.rosmap import MAX_CELLS, parse_map_yaml
from planner.scene.errors import MapTooBig, MissingEndpoints, SceneError
from planner.scene.model import Scene

__all__ = ["MAP_SUFFIXES", "IMAGE_SUFFIXES", "MAX_ZIP_MEMBERS", "MapParts", "bundle_from_zip",
           "bundle_image", "read_map_bundle", "load_with_endpoints", "map_free_cells",
           "blocked_runs", "free_endpoints",
           "placed_note"]

MAP_SUFFIXES = frozenset({".yaml", ".yml"})
IMAGE_SUFFIXES = frozenset({".pgm", ".png", ".bmp", ".jpg", ".jpeg", ".tif", ".tiff", ".gif",
                            ".ppm", ".pnm", ".webp"})
MAX_ZIP_MEMBERS = 8
"""Most files in an uploaded zip (a map is a YAML and an image; a README may come along)."""
MAX_UPLOAD_RUNS = 25_000
"""Most runs of blocked cells (row by row) in an uploaded map. The loader turns each run into
a box and unions them (about 60 us a run: a 600 x 600 map of noise, 76 000 runs, took 5.4 s
and 190 MB), so a hostile upload is refused from its pixels before that; the TurtleBot3
SLAM map (384 x 384 cells) has 547 runs, the shipped warehouse 292."""
MARGINS = (0.05, 0.02, 0.01)
"""Clearance of default S/T from obstacles and walls, as fractions of the size of the free
ground they are placed in, tried in turn until some is left."""

XY = tuple[float, float]


def _refuse(msg: str) -> SceneError:
    return SceneError(" ".join(msg.split()))


def _unsafe(raw: str) -> str | None:
    """Why a file name from an upload could leave the bundle (None: it cannot): control
    characters or ``\\``, an absolute path (``/``, ``~``, a drive letter), or ``..``."""
    if any(ord(c) < 32 for c in raw) or "\\" in raw:
        return "control characters or '\\' in the name"
    if raw.startswith(("/", "~")) or re.match(r"^[A-Za-z]:", raw):
        return "an absolute path"
    if ".." in raw.split("/"):
        return "'..' in the path"
    return None


def _member_name(zip_name: str, raw: str) -> str:
    """A zip member's path inside the bundle (posix, normalised), or a refusal."""
    why = _unsafe(raw)
    if why is not None:
        raise _refuse(f"{zip_name}: member {raw[:60]!r}: {why}")
    return posixpath.normpath(raw)


def _mib(n: int) -> str:
    return f"{n / 2**20:.3g} MiB"


def _ignored(name: str) -> bool:
    """Files a zip tool adds beside the map (macOS resource forks, dot files)."""
    return name.startswith("__MACOSX/") or posixpath.basename(name).startswith(".")


def bundle_from_zip(zip_name: str, content: bytes, max_bytes: int) -> dict[str, bytes]:
    """The files of an uploaded zip (bundle path -> bytes), read within limits.

    Raises:
        SceneError: not a zip, too many members, a member name that leaves the bundle, more
            than ``max_bytes`` in all (declared or inflated), an encrypted or unsupported
            member.
    """
    try:
        with zipfile.ZipFile(io.BytesIO(content)) as zf:
            infos = [i for i in zf.infolist() if not i.is_dir()]
            if len(infos) > MAX_ZIP_MEMBERS:
                raise _refuse(f"{zip_name}: {len(infos)} files, more than the limit of "
                              f"{MAX_ZIP_MEMBERS} (a map is its YAML and its image)")
            declared = sum(i.file_size for i in infos)
            if declared > max_bytes:
                raise _refuse(f"{zip_name}: {_mib(declared)} unpacked, more than the upload "
                              f"limit of {_mib(max_bytes)}")
            files: dict[str, bytes] = {}
            left = max_bytes
            for info in infos:
                name = _member_name(zip_name, info.filename)
                if _ignored(name):
                    continue
                if name in files:
                    raise _refuse(f"{zip_name}: {name} is in the zip twice")
                with zf.open(info) as member:
                    data = member.read(left + 1)  # a header may lie about the size
                if len(data) > left:
                    raise _refuse(f"{zip_name}: more than the upload limit of "
                                  f"{_mib(max_bytes)} unpacked")
                left -= len(data)
                files[name] = data
    except SceneError:
        raise
    except (zipfile.BadZipFile, zipfile.LargeZipFile, RuntimeError, NotImplementedError,
            EOFError, OSError, ValueError, zlib.error) as exc:
        # RuntimeError: an encrypted member; NotImplementedError: a compression method
        raise _refuse(f"{zip_name}: not a readable zip ({type(exc).__name__}: "
                      f"{str(exc)[:100]})") from None
    return files


def _yaml_image(shown: str, content: bytes) -> Any:
    """The ``image:`` value of a map YAML (what the loader will open)."""
    image = parse_map_yaml(shown, content).get("image")
    if not isinstance(image, str) or not image.strip():
        raise _refuse(f"{shown}: missing 'image' (the occupancy grid's file name)")
    return image


def bundle_image(yaml_member: str, content: bytes, shown: str) -> str:
    """The bundle path of the image a map YAML names, resolved inside the upload only.

    Raises:
        SceneError: an absolute name, ``..``, or a YAML that names no image.
    """
    image = _yaml_image(shown, content)
    if _unsafe(image) is not None:
        raise _refuse(f"{shown}: image {image[:80]!r} refused: an upload's map image must be "
                      f"a relative name inside the upload (no absolute path, no '..'), e.g. "
                      f"image: map.pgm")
    return posixpath.normpath(posixpath.join(posixpath.dirname(yaml_member), image))


def read_map_bundle(files: dict[str, bytes], yaml_member: str, shown: str
                    ) -> tuple[Scene, tuple[str, ...]]:
    """A ROS map from uploaded files: the loader on a private copy of just these files.

    ``shown`` names the upload in messages (the temporary directory never appears). Returns
    the scene and which of ``"start"``/``"target"`` were placed (:func:`load_with_endpoints`).

    Raises:
        SceneError: the YAML's image is not in the bundle, or anything the loader refuses.
    """
    image = bundle_image(yaml_member, files[yaml_member], shown)
    if image not in files:
        raise _refuse(f"{shown}: the map's image {image} is not in the upload (upload the "
                      f"YAML and its image as one .zip, or one after the other)")
    with tempfile.TemporaryDirectory(prefix="antlink-map-") as tmp:
        root = Path(tmp).resolve()
        try:
            for name, data in files.items():
                target = root / name
                target.parent.mkdir(parents=True, exist_ok=True)
                target.write_bytes(data)
        except OSError as exc:  # a file and a folder of the same name, say
            raise _refuse(f"{shown}: cannot unpack: {exc.strerror or exc}") from None
        _check_runs(root / yaml_member, shown)
        try:
            return load_with_endpoints(root / yaml_member)
        except SceneError as exc:
            text = str(exc).replace(f"{root}/", "").replace(str(root), "")
            raise _refuse(f"{shown}: {text}" if not text.startswith(shown) else text) from None


def blocked_runs(free: Any) -> int:
    """Runs of blocked (not free) cells, row by row: the boxes the loader would union."""
    return len(_runs(~free)[0])


def _check_runs(yaml_path: Path, shown: str) -> None:
    """Refuse a map too detailed for a tab's worker before the loader builds its polygons
    (a map whose pixels cannot be read is left to the loader's message)."""
    try:
        free = map_free_cells(yaml_path)
    except MapTooBig as exc:  # not the loader's message: it names a flag no browser has
        w, h = exc.size
        raise _refuse(f"{shown}: the map's image is {w} x {h} cells, more than the viewer's "
                      f"upload limit of {exc.limit} cells") from None
    except SceneError:
        return
    runs = blocked_runs(free)
    if runs > MAX_UPLOAD_RUNS:
        raise _refuse(f"{shown}: the map has {runs} runs of occupied or unknown cells, more "
                      f"than the viewer's upload limit of {MAX_UPLOAD_RUNS} (too detailed to "
                      f"turn into obstacles here; antlink solve takes it)")


def load_with_endpoints(name_or_path: str | Path, *, radius: float | None = None,
                        start: Sequence[float] | None = None,
                        target: Sequence[float] | None = None,
                        unknown: str | None = None,
                        max_cells: int | None = None) -> tuple[Scene, tuple[str, ...]]:
    """:func:`planner.formats.load.load_scene`, except that a ROS map with no start or target (in
    its YAML or given) gets them placed on free ground (:func:`free_endpoints`).

    Returns the scene and the names of the end points placed (empty: none).

    Raises:
        SceneError: what the loader raises for anything else.
    """
    try:
        return load_scene(name_or_path, radius=radius, start=start, target=target,
                          unknown=unknown, max_cells=max_cells), ()
    except MissingEndpoints as exc:  # its cells read, no outline built yet
        missing, data, grid = exc.missing, exc.data, exc.grid
    r = float(radius if radius is not None else data.get("radius", 0.0))
    keep_s = None if "start" in missing else (start if start is not None else data["start"])
    keep_t = None if "target" in missing else (target if target is not None else data["target"])
    s, t = free_endpoints(~grid.blocked, data["bounds"], r, start=keep_s, target=keep_t)
    scene = load_scene(name_or_path, radius=radius, start=s, target=t, unknown=unknown,
                       max_cells=max_cells)
    return scene, missing


def map_free_cells(yaml_path: str | Path, unknown: str | None = None,
                   max_cells: int = MAX_CELLS) -> Any:
    """The free cells of a ROS map (a boolean array, row 0 at the image's top), as the
    loader classifies them (:func:`planner.formats.rosmap.map_grid`).

    Raises:
        MapTooBig: an image of more than ``max_cells`` cells (from its header).
        SceneError: an unreadable YAML or image.
    """
    from planner.formats.rosmap import map_grid

    return ~map_grid(yaml_path, unknown=unknown, max_cells=max_cells).blocked


def free_endpoints(free: Any, bounds: Sequence[float], radius: float = 0.0, *,
                   start: Sequence[float] | None = None,
                   target: Sequence[float] | None = None) -> tuple[XY, XY]:
    """Two points on free ground far apart (see the module's docstring); a given ``start``
    or ``target`` is kept and the other placed as far from it as the free ground allows.

    ``free``: the map's free cells (:func:`map_free_cells`) over ``bounds``.

    Raises:
        SceneError: no free ground with more than ``radius`` clearance.
    """
    import numpy as np
    from scipy import ndimage

    h, w = free.shape
    xmin, ymin, xmax, ymax = map(float, bounds)
    res = (xmax - xmin) / w
    # distance (cells) from each free cell's centre to the nearest blocked cell or the border
    dist = ndimage.distance_transform_edt(np.pad(free, 1, constant_values=False))[1:-1, 1:-1]
    # + 1.5 cells: the obstacles' outlines lie up to a cell off the blocked cells
    safe = dist > max(1.25 * radius / res, 2.0) + 1.5
    if not safe.any():
        raise _refuse(f"the map has no free ground for S and T with {max(radius, 2 * res):g} "
                      f"clearance; give --start X Y and --target X Y")
    labels, count = ndimage.label(safe)  # pieces connected with that clearance
    rows, cols = np.nonzero(safe)
    pts = np.column_stack([xmin + (cols + 0.5) * res, ymin + (h - 1 - rows + 0.5) * res])
    lab = labels[rows, cols]
    given = start if start is not None else target
    if given is not None:  # the piece holding the given point, else the nearest one
        g = np.asarray(given, dtype=float)
        piece = lab[int(np.argmin(np.hypot(*(pts - g).T)))]
    else:
        piece = int(np.argmax(np.bincount(lab, minlength=count + 1)[1:])) + 1
    inside = lab == piece
    pts, clear = pts[inside], dist[rows[inside], cols[inside]] * res
    size = float(np.ptp(pts, axis=0).max()) + res
    for frac in MARGINS:  # as far from walls as the piece's size allows
        roomy = clear >= frac * size
        if roomy.any():
            pts = pts[roomy]
            break

    def farthest(a: Any) -> Any:
        return pts[int(np.argmax(np.hypot(*(pts - a).T)))]

    digits = max(0, math.ceil(-math.log10(res / 4)))  # rounding moves a point < res / 4

    def nice(p: Any) -> XY:
        return (round(float(p[0]), digits) + 0.0, round(float(p[1]), digits) + 0.0)

    if given is not None:
        other = nice(farthest(np.asarray(given, dtype=float)))
        kept = (float(given[0]), float(given[1]))
        return (kept, other) if start is not None else (other, kept)
    b = farthest(pts[0])  # pts[0]: the top row's leftmost cell (deterministic)
    a = farthest(b)
    s, t = sorted((nice(a), nice(b)))
    return s, t


def placed_note(scene: Scene, which: Sequence[str]) -> str:
    """One sentence saying which end points were placed, and where."""
    where = {"start": f"S at ({_num(scene.start)})", "target": f"T at ({_num(scene.target)})"}
    return (f"{Path(scene.source).name} has no {' or '.join(which)}: placed "
            f"{' and '.join(where[k] for k in which)} on free ground far apart")


def _num(p: Sequence[float]) -> str:
    return ", ".join(f"{v:g}" for v in p)


class MapParts:
    """A ROS map uploaded one file at a time: the latest YAML and the latest image, until
    they belong together (then :meth:`add` returns the bundle and forgets them). Used by one
    session's worker only."""

    def __init__(self) -> None:
        self.yaml: tuple[str, bytes] | None = None
        self.image: tuple[str, bytes] | None = None

    def add(self, name: str, content: bytes) -> tuple[dict[str, bytes], str] | str:
        """Keep an uploaded YAML or image. Returns ``(files, yaml name)`` once the YAML's
        image is here, else what is still missing (a sentence for the user).

        Raises:
            SceneError: a YAML whose image is not a plain relative name.
        """
        base = posixpath.basename(name.replace("\\", "/")) or "upload"
        if Path(base).suffix.lower() in MAP_SUFFIXES:
            image = bundle_image(base, content, base)  # refuses /etc/..., ../x at once
            self.yaml = (base, content)
        else:
            self.image = (base, content)
            if self.yaml is None:
                return (f"kept image {base}: now upload the map's YAML (or one .zip of "
                        f"both)")
            image = bundle_image(*self.yaml, self.yaml[0])
        if self.image is None or posixpath.basename(image) != self.image[0]:
            if self.image is not None and self.yaml is not None and base == self.image[0]:
                return (f"kept image {base}, but {self.yaml[0]} names image {image}: upload "
                        f"that one")
            return f"kept {self.yaml[0]}: now upload its image {posixpath.basename(image)}"
        assert self.yaml is not None
        files = {self.yaml[0]: self.yaml[1], image: self.image[1]}
        yaml_name = self.yaml[0]
        self.yaml = self.image = None
        return files, yaml_name
