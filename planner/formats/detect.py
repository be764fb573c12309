"""Which format a scene file is: the format names, the choice by extension or content, and
where a WKT scene's sidecar lies.

The standard library only: the command line builds its ``--format`` choices and picks an
output's format from these before it has imported numpy (``antlink convert --help``).
"""

from __future__ import annotations

import re
from pathlib import Path

__all__ = ["FORMATS", "WRITABLE", "STDIN", "format_of", "sidecar_path"]

FORMATS = ("json", "geojson", "wkt", "rosmap")
WRITABLE = ("json", "geojson", "wkt")
STDIN = "<stdin>"
"""The source name of a scene read from standard input (``-``)."""
_BY_EXTENSION = {".json": "json", ".geojson": "geojson", ".wkt": "wkt", ".yaml": "rosmap",
                 ".yml": "rosmap"}


def format_of(path: str | Path, head: bytes | None = None) -> str | None:
    """The format a file name (or, failing that, its first bytes) says, or None."""
    fmt = _BY_EXTENSION.get(Path(path).suffix.lower()) if str(path) != "-" else None
    if fmt is not None or head is None:
        return fmt
    text = head.lstrip(b"\xef\xbb\xbf \t\r\n")
    if text.startswith((b"{", b"[")):
        return "json"
    if re.search(rb"(?m)^\s*image\s*:", head):
        return "rosmap"
    return "wkt"


def sidecar_path(path: str | Path) -> Path:
    """Where a WKT scene's antlink fields are kept: ``FILE.wkt.json`` beside ``FILE.wkt``."""
    p = Path(path)
    return p.with_name(p.name + ".json")
