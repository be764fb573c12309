"""The user's scene directory: what a user saves, uploads or edits in the viewer, kept on disk.

Nothing a user makes in the browser should be lost to a reload, a closed tab or a server
restart. So the viewer writes here (``antlink serve --scenes-dir DIR``; by default
``<user data dir>/antlink/scenes`` from ``platformdirs``, e.g. ``~/.local/share/antlink/scenes``
on Linux):

- ``autosave-<scene>-<date>-<time>-<n>.json``: the edited scene of one session, rewritten after
  every edit once the user has paused (the viewer's quiet interval); the newest
  ``MAX_AUTOSAVES`` are kept;
- ``<name>.json``: "Save as" and uploads.

``$ANTLINK_SCENES_DIR`` overrides the default (the test suite points it at a temporary one).

Every file is a plain scene file (``antlink solve DIR/x.json`` opens it), written atomically
(a temporary file in the same directory, flushed, then ``os.replace``), so a crash mid-write
leaves the previous version, never half a file. The viewer lists them as ``user/<stem>``.
"""

from __future__ import annotations

import json
import os
import re
import threading
import time
from pathlib import Path

from planner.atomic import write_files
from planner.formats.load import load_scene
from planner.scene.errors import SceneError
from planner.scene.model import Scene

__all__ = ["UserScenes", "default_dir", "check_name", "atomic_write", "PREFIX",
           "MAX_AUTOSAVES"]

PREFIX = "user/"
"""Scene picker entries of user scenes start with this (shipped scenes have bare names)."""
MAX_AUTOSAVES = 30
"""Autosaves kept; older ones are deleted when a session starts a new one."""
MAX_NAME = 64

_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9 _.+-]*")
_AUTOSAVE = "autosave-"


def default_dir() -> Path:
    """Where user scenes go unless ``--scenes-dir`` says otherwise: ``$ANTLINK_SCENES_DIR``
    if set, else the user data directory's ``antlink/scenes``."""
    env = os.environ.get("ANTLINK_SCENES_DIR")
    if env:
        return Path(env)
    import platformdirs

    return Path(platformdirs.user_data_dir("antlink", appauthor=False)) / "scenes"


def check_name(name: str) -> str:
    """A user-given scene name as a safe file stem (no path, no traversal), or SceneError."""
    if not isinstance(name, str):
        raise SceneError(f"a scene name must be text, got {type(name).__name__}")
    stem = name.strip()
    if stem.lower().endswith(".json"):
        stem = stem[:-5].rstrip()
    if not stem:
        raise SceneError("give the scene a name first")
    if len(stem) > MAX_NAME:
        raise SceneError(f"scene name has {len(stem)} characters, more than {MAX_NAME}")
    if not _NAME.fullmatch(stem) or ".." in stem:
        raise SceneError(f"scene name {stem[:40]!r}: use letters, digits, space, _ . + - "
                         "(starting with a letter or digit; no / or ..)")
    if stem.lower().startswith(_AUTOSAVE):
        raise SceneError(f"scene name {stem[:40]!r}: names starting with 'autosave-' are the "
                         "viewer's own")
    return stem


def atomic_write(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` so that a reader sees the old file or the new, never half
    (``planner.atomic.write_files``, in a directory made if missing)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    write_files({path: data})


def scene_bytes(scene: Scene) -> bytes:
    """A scene as the bytes of its scene file."""
    return (json.dumps(scene.to_dict(), indent=1) + "\n").encode()


class UserScenes:
    """One user scene directory (created on first write)."""

    def __init__(self, directory: str | Path | None = None) -> None:
        self.dir = Path(directory) if directory is not None else default_dir()
        self._lock = threading.Lock()
        self._count = 0

    def entries(self) -> list[str]:
        """Picker entries (``user/<stem>``): named scenes by name, then autosaves newest first."""
        try:
            files = [p for p in self.dir.glob("*.json") if p.is_file()]
        except OSError:
            return []
        named = sorted(p.stem for p in files if not p.stem.startswith(_AUTOSAVE))
        autos = [p.stem for p in sorted((p for p in files if p.stem.startswith(_AUTOSAVE)),
                                        key=_mtime, reverse=True)]
        return [PREFIX + s for s in named + autos]

    def path(self, entry: str) -> Path:
        """The file of a picker entry (SceneError for anything that is not one of ours)."""
        if not isinstance(entry, str) or not entry.startswith(PREFIX):
            raise SceneError(f"not a user scene: {str(entry)[:60]!r}")
        stem = entry[len(PREFIX):]
        if not (_NAME.fullmatch(stem) and ".." not in stem and len(stem) <= 2 * MAX_NAME):
            raise SceneError(f"not a user scene: {entry[:60]!r}")
        return self.dir / f"{stem}.json"

    def load(self, entry: str) -> Scene:
        """Load a user scene by its picker entry (validated like any scene file)."""
        p = self.path(entry)
        if not p.is_file():
            raise SceneError(f"user scene {entry[:60]!r} is gone from {self.dir}")
        return load_scene(p)

    def save(self, scene: Scene, name: str) -> str:
        """Save ``scene`` as ``<name>.json`` (replacing one of that name); its picker entry."""
        stem = check_name(name)
        with self._lock:
            atomic_write(self.dir / f"{stem}.json", scene_bytes(scene))
        return PREFIX + stem

    def new_autosave(self, base: str) -> str:
        """A fresh autosave entry for a session editing scene ``base`` (prunes old ones)."""
        slug = re.sub(r"[^A-Za-z0-9_.+-]+", "-", base).strip("-.")[:40] or "scene"
        with self._lock:
            self._count += 1
            stamp = time.strftime("%Y%m%d-%H%M%S")
            stem = f"{_AUTOSAVE}{slug}-{stamp}-{os.getpid() % 10000}-{self._count}"
            self._prune()
        return PREFIX + stem

    def autosave(self, scene: Scene, entry: str) -> Path:
        """Write the autosave ``entry`` (from :meth:`new_autosave`) atomically."""
        p = self.path(entry)
        with self._lock:
            atomic_write(p, scene_bytes(scene))
        return p

    def _prune(self) -> None:
        try:
            autos = sorted((p for p in self.dir.glob(f"{_AUTOSAVE}*.json") if p.is_file()),
                           key=_mtime, reverse=True)
        except OSError:
            return
        for old in autos[MAX_AUTOSAVES - 1:]:
            try:
                old.unlink()
            except OSError:
                pass


def _mtime(p: Path) -> float:
    try:
        return p.stat().st_mtime
    except OSError:  # deleted meanwhile
        return 0.0
