"""ROS maps in the viewer: a map uploaded as one zip or as its YAML and image one after the
other (a map without S and T gets them from :mod:`planner.formats.endpoints`). No viser here.

An uploaded map is read by the same loader as a file (:func:`planner.formats.load.load_scene`) from
a private temporary directory holding only the uploaded files. The YAML's ``image:`` is
resolved inside that bundle only: an absolute name or one with ``..`` is refused before the
loader runs, and so is a name that is not one of the uploaded files, so an upload can never
make the server open a file of its own disk. A zip is checked before anything is extracted:
at most :data:`MAX_ZIP_MEMBERS` files, member names relative and without ``..``, the sizes
it declares and the bytes it really inflates to both within the caller's byte limit.
"""

from __future__ import annotations

import io
import posixpath
import re
import tempfile
import zipfile
import zlib
from pathlib import Path
from typing import Any

from planner.formats.endpoints import load_with_endpoints, map_free_cells
from planner.formats.outlines import blocked_runs as _runs
from planner.formats.rosmap import parse_map_yaml
from planner.scene.errors import MapTooBig, SceneError
from planner.scene.model import Scene

__all__ = ["MAP_SUFFIXES", "IMAGE_SUFFIXES", "MAX_ZIP_MEMBERS", "MapParts", "bundle_from_zip",
           "bundle_image", "read_map_bundle", "blocked_runs"]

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
