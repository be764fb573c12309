"""Handlers of the edit tab's file requests: Save as, download, upload, Random, reopen the
last autosave, and the autosave itself (into :mod:`planner.userscenes`'s directory).

An upload is checked like a file given to ``antlink solve`` (it is loaded with
:func:`planner.scene.load_scene` from a private temporary directory, so every limit and check
of the loader applies), plus the viewer's own limits: its size and obstacle count.
"""

from __future__ import annotations

import tempfile
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from planner.scene import SceneError, load_scene
from planner.userscenes import PREFIX, UserScenes, check_name, scene_bytes
from viewer.editor import open_scene, show_choices

if TYPE_CHECKING:
    from viewer.session import Session

MAX_UPLOAD_BYTES = 2 * 1024 * 1024
"""Largest uploaded scene file (a 150-obstacle forest is about 40 KB)."""
MAX_UPLOAD_OBSTACLES = 400
"""Most obstacles of an uploaded scene: its free space is built in the tab's worker."""
UPLOAD_SUFFIXES = frozenset({".json", ".geojson", ".wkt", ".txt"})


def on_random(s: Session, _value: Any, client: Any) -> None:
    from planner.randomscene import random_scene

    panel = s.panels.edit
    n, seed = int(panel.random_n.value), int(panel.random_seed.value)
    scene = random_scene(n, seed)
    entry = None
    if s.editor.store is not None:
        entry = s.editor.store.new_autosave(f"random-{n}-{seed}")
        s.editor.store.autosave(scene, entry)
    open_scene(s, scene, entry, client, f"random scene ({n} obstacles, seed {seed})")
    panel.random_seed.value = seed + 1  # the next click gives another scene


def on_save_as(s: Session, value: Any, client: Any) -> None:
    ed = s.editor
    if ed.store is None:
        raise SceneError("this server has no scene directory")
    stem = check_name(value)
    scene = replace(ed.scene, name=stem)
    entry = ed.store.save(scene, stem)
    if ed.stack is not None:
        ed.stack.apply(scene)  # the name is part of the scene (undo gives the old one back)
    s.entry = entry
    show_choices(s)
    s.notify(client, "Saved", f"{entry} ({ed.store.dir / (stem + '.json')})", color="green")
    ed.show(f"Saved as **{entry}**.")


def on_download(s: Session, _value: Any, client: Any) -> None:
    scene = s.editor.scene
    name = Path(s.entry).name.replace(" ", "_") if s.entry else scene.name
    data = scene_bytes(scene)
    for c in ([client] if client is not None else s.clients()):
        c.send_file_download(f"{name}.json", data, save_immediately=True)


def on_upload(s: Session, value: Any, client: Any) -> None:
    ed = s.editor
    name = str(getattr(value, "name", ""))[:120] or "upload"
    content = getattr(value, "content", None)
    if not isinstance(content, (bytes, bytearray)):
        raise ValueError("the upload carried no file")
    shown = Path(name).name
    if len(content) > MAX_UPLOAD_BYTES:
        raise SceneError(f"{shown}: {len(content)} bytes, more than the upload limit of "
                         f"{MAX_UPLOAD_BYTES // (1024 * 1024)} MiB")
    suffix = Path(shown).suffix.lower()
    if suffix not in UPLOAD_SUFFIXES:
        raise SceneError(f"{shown}: not a scene file (expected "
                         f"{', '.join(sorted(UPLOAD_SUFFIXES))})")
    with tempfile.TemporaryDirectory(prefix="antlink-upload-") as tmp:
        path = Path(tmp) / f"upload{suffix}"
        path.write_bytes(bytes(content))
        try:
            scene = load_scene(path)
        except SceneError as exc:
            raise SceneError(str(exc).replace(str(path), shown)) from None
    if len(scene.obstacles) > MAX_UPLOAD_OBSTACLES:
        raise SceneError(f"{shown}: {len(scene.obstacles)} obstacles, more than the viewer's "
                         f"upload limit of {MAX_UPLOAD_OBSTACLES} (antlink solve takes it)")
    scene = replace(scene, source=shown)
    entry = None
    if ed.store is not None:
        entry = ed.store.save(scene, _free_stem(ed.store, Path(shown).stem))
    open_scene(s, scene, entry, client, f"uploaded {shown}")


def on_restore(s: Session, _value: Any, client: Any) -> None:
    ed = s.editor
    autos = [e for e in (ed.store.entries() if ed.store else [])
             if e.startswith(PREFIX + "autosave-")]
    if not autos:
        raise SceneError("no autosave yet: edits are autosaved as you make them")
    from viewer.handlers import on_scene

    on_scene(s, autos[0], client)


def on_autosave(s: Session, _value: Any, _client: Any) -> None:
    s.editor.write()


FILES = {
    "random": on_random, "save_as": on_save_as, "download": on_download,
    "upload": on_upload, "restore": on_restore, "autosave": on_autosave,
}


def _free_stem(store: UserScenes, stem: str) -> str:
    try:
        stem = check_name(stem)
    except SceneError:
        stem = "upload"
    taken = set(store.entries())
    if PREFIX + stem not in taken:
        return stem
    k = 2
    while f"{PREFIX}{stem}-{k}" in taken:
        k += 1
    return f"{stem}-{k}"
