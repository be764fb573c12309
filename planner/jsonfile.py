"""Reading a user's JSON file within limits: size, type of file, encoding, depth, numbers, keys.

Scene files and colony configs come from users. A careless or hostile file must give one line,
never hang (a FIFO), never exhaust memory (``/dev/zero``, a 50 MB file), never recurse without
bound (10 000 nested lists), and never carry text that cannot be printed (a lone surrogate).
Every refusal raises :class:`JSONFileError`, a ``ValueError`` whose message is one line
starting with the file's name.

Decisions (documented in ``docs/scene-format.md``):

- only regular files are read; the type is checked on the opened descriptor (opened
  non-blocking, so a FIFO without a writer cannot block the open), before any byte is read;
- at most ``max_bytes`` are read (the size is checked before reading and the read is capped,
  so a file that grows meanwhile is still refused);
- UTF-8 only; a UTF-8 byte-order mark is skipped (editors on Windows write one), UTF-16/32
  and NUL bytes are refused with a hint;
- containers nested deeper than ``max_depth`` are refused, and so are files of more than
  ``max_values`` values (counted before parsing as commas plus opening brackets, an upper
  bound), which bounds the parsed file's memory;
- a key repeated in one object is refused (``json`` would silently keep the last one);
- every string, key or value, must be valid Unicode (no unpaired surrogates);
- number literals too large for a float (``1e400``, a 4000-digit integer) are kept as
  :class:`HugeNumber` (a float, infinite when out of float range) that remembers its text, so
  the caller can refuse them by name instead of the parser raising an overflow.
"""

from __future__ import annotations

import codecs
import json
import math
import os
import stat
from pathlib import Path
from typing import Any

__all__ = ["JSONFileError", "HugeNumber", "read_json_file", "parse_json", "read_limited",
           "decode_text", "MAX_BYTES", "MAX_DEPTH", "MAX_VALUES", "number_text", "quote"]

MAX_BYTES = 16 * 1024 * 1024
"""Default size limit of a JSON file (16 MiB: a 10 000-obstacle scene takes about 1.5 MB)."""

MAX_DEPTH = 32
"""Default nesting limit (a scene needs 4 levels: object, obstacles, polygon, vertex)."""

MAX_VALUES = 1_000_000
"""Default limit on the number of JSON values (a 10 000-obstacle scene holds about 200 000).
Memory of the parsed file is bounded by this, not by its size: 16 MiB of ``[],`` would be
5.6 million lists and 860 MB."""

# Integer literals with more digits than this are not converted (Python refuses > 4300
# digits); 101 digits covers every integer up to the coordinate limit 1e100 (10**100 itself),
# so an integer scene is accepted exactly where the same scene written as floats is.
_LONG_INT_DIGITS = 101


class JSONFileError(ValueError):
    """A JSON file that cannot be read or parsed within the limits; the message is one line."""


class HugeNumber(float):
    """A number literal beyond what a coordinate can be: its float value plus its text.

    The value is ``inf``/``-inf`` when the literal exceeds the float range (``1e400``) and the
    nearest float otherwise (a 45-digit integer).
    """

    text: str

    def __new__(cls, text: str) -> HugeNumber:
        obj = super().__new__(cls, float(text))
        obj.text = text
        return obj

    def __repr__(self) -> str:
        return number_text(self)


def number_text(value: float, width: int = 24) -> str:
    """How a number is shown in messages: the file's literal for a :class:`HugeNumber`."""
    if isinstance(value, HugeNumber):
        t = value.text
        digits = sum(ch.isdigit() for ch in t)
        return t if len(t) <= width else f"{t[:12]}... ({digits} digits)"
    return f"{value:.6g}" if isinstance(value, float) else str(value)


class _DuplicateKey(Exception):
    def __init__(self, key: str) -> None:
        self.key = key


def _pairs(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out = dict(pairs)
    if len(out) != len(pairs):
        seen: set[str] = set()
        for k, _ in pairs:
            if k in seen:
                raise _DuplicateKey(k)
            seen.add(k)
    return out


def _parse_int(text: str) -> int | float:
    return int(text) if len(text.lstrip("-")) <= _LONG_INT_DIGITS else HugeNumber(text)


def _parse_float(text: str) -> float:
    value = float(text)
    return value if math.isfinite(value) else HugeNumber(text)


def quote(text: str, width: int = 40) -> str:
    """A string as shown in one-line messages: ASCII-escaped, quoted and shortened."""
    shown = ascii(text[:width])
    return shown if len(text) <= width else shown[:-1] + "...'"


def read_json_file(path: str | Path, *, max_bytes: int = MAX_BYTES,
                   max_depth: int = MAX_DEPTH, max_values: int = MAX_VALUES) -> Any:
    """Read, decode and parse a JSON file within the limits above.

    Raises:
        JSONFileError: one line naming the file and the problem.
    """
    src = str(path)
    return parse_json(src, _read_limited(src, max_bytes), max_depth=max_depth,
                      max_values=max_values)


def parse_json(src: str, data: bytes, *, max_depth: int = MAX_DEPTH,
               max_values: int = MAX_VALUES) -> Any:
    """Decode and parse JSON bytes already read (standard input) with the checks of
    :func:`read_json_file`; ``src`` names them in messages.

    Raises:
        JSONFileError: one line naming ``src`` and the problem.
    """
    text = _decode(src, data)
    values = text.count(",") + text.count("[") + text.count("{") + 1
    if values > max_values:
        raise JSONFileError(f"{src}: holds up to {values} JSON values (commas and brackets), "
                            f"more than the limit of {max_values}")
    try:
        value = json.loads(text, object_pairs_hook=_pairs, parse_int=_parse_int,
                           parse_float=_parse_float)
    except json.JSONDecodeError as exc:
        if not text.strip():
            raise JSONFileError(f"{src}: the file is empty (expected a JSON object)") from None
        raise JSONFileError(f"{src}: invalid JSON at line {exc.lineno} column {exc.colno}: "
                            f"{exc.msg}") from None
    except RecursionError:
        raise JSONFileError(f"{src}: JSON nested more than {max_depth} levels deep") from None
    except _DuplicateKey as exc:
        raise JSONFileError(f"{src}: key {quote(exc.key)} appears twice in one object "
                            f"(JSON would silently keep the last)") from None
    _check_tree(src, value, max_depth)
    return value


def read_limited(path: str | Path, max_bytes: int, kind: str = "JSON file") -> bytes:
    """The bytes of a regular file of at most ``max_bytes``, read with the checks above
    (for the other scene formats: WKT text, a map's YAML and image); ``kind`` names what a
    directory is not in the message.

    Raises:
        JSONFileError: one line naming the file and the problem.
    """
    return _read_limited(str(path), max_bytes, kind)


def _read_limited(src: str, max_bytes: int, kind: str = "JSON file") -> bytes:
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0) \
        | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_BINARY", 0)
    try:
        fd = os.open(src, flags)
    except FileNotFoundError:
        raise JSONFileError(f"{src}: no such file") from None
    except PermissionError:
        raise JSONFileError(f"{src}: cannot read file: permission denied") from None
    except OSError as exc:
        raise JSONFileError(f"{src}: cannot open file: {exc.strerror or exc}") from None
    except ValueError:  # a NUL byte in the name
        raise JSONFileError(f"{quote(src)}: not a usable file name") from None
    try:
        info = os.fstat(fd)
        if stat.S_ISDIR(info.st_mode):
            raise JSONFileError(f"{src}: is a directory, not a {kind}")
        if not stat.S_ISREG(info.st_mode):
            kind = ("a FIFO" if stat.S_ISFIFO(info.st_mode) else
                    "a device" if stat.S_ISCHR(info.st_mode) or stat.S_ISBLK(info.st_mode) else
                    "a socket" if stat.S_ISSOCK(info.st_mode) else "not a plain file")
            raise JSONFileError(f"{src}: is {kind}; only regular files are read")
        if info.st_size > max_bytes:
            raise JSONFileError(f"{src}: file is {_size(info.st_size)}, more than the "
                                f"{_size(max_bytes)} limit")
        chunks: list[bytes] = []
        total = 0
        while total <= max_bytes:
            try:
                chunk = os.read(fd, min(1 << 20, max_bytes + 1 - total))
            except BlockingIOError:  # pragma: no cover - regular files never block
                continue
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
        if total > max_bytes:  # it grew after the check
            raise JSONFileError(f"{src}: file is more than the {_size(max_bytes)} limit")
        return b"".join(chunks)
    except OSError as exc:
        raise JSONFileError(f"{src}: cannot read file: {exc.strerror or exc}") from None
    finally:
        os.close(fd)


def _size(n: int) -> str:
    return f"{n / 2**20:.1f} MiB" if n >= 2**20 else f"{n} bytes"


def decode_text(src: str, data: bytes, kind: str = "JSON") -> str:
    """A file's bytes as UTF-8 text (a BOM skipped; UTF-16/32 and NUL bytes refused with a
    hint), for the text scene formats too; ``kind`` names the expected text.

    Raises:
        JSONFileError: one line naming the file and the offending byte.
    """
    return _decode(src, data, kind)


def _decode(src: str, data: bytes, kind: str = "JSON") -> str:
    if data.startswith((codecs.BOM_UTF32_LE, codecs.BOM_UTF32_BE)):
        raise JSONFileError(f"{src}: file is UTF-32 text; save it as UTF-8")
    if data.startswith((codecs.BOM_UTF16_LE, codecs.BOM_UTF16_BE)):
        raise JSONFileError(f"{src}: file is UTF-16 text; save it as UTF-8")
    if data.startswith(codecs.BOM_UTF8):
        data = data[len(codecs.BOM_UTF8):]
    nul = data.find(b"\x00")
    if nul >= 0:
        raise JSONFileError(f"{src}: file holds a NUL byte at offset {nul}: not UTF-8 {kind} "
                            f"text (UTF-16 without a byte-order mark, or binary?)")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise JSONFileError(f"{src}: not UTF-8 text: byte 0x{data[exc.start]:02x} at offset "
                            f"{exc.start} (line {line})") from None


def _check_tree(src: str, value: Any, max_depth: int) -> None:
    """Depth limit and valid Unicode in every string, without recursion."""
    if isinstance(value, str):
        _check_text(src, value)
    if not isinstance(value, (list, dict)):
        return
    stack = [(value, 1)]
    while stack:
        node, depth = stack.pop()
        if depth > max_depth:
            raise JSONFileError(f"{src}: JSON nested more than {max_depth} levels deep")
        items = node.items() if isinstance(node, dict) else ((None, v) for v in node)
        for key, item in items:
            if key is not None:
                _check_text(src, key)
            if isinstance(item, (list, dict)):
                stack.append((item, depth + 1))
            elif isinstance(item, str):
                _check_text(src, item)


def _check_text(src: str, text: str) -> None:
    if text.isascii():
        return
    try:
        text.encode("utf-8")
    except UnicodeEncodeError as exc:
        raise JSONFileError(f"{src}: string {quote(text)} holds an unpaired surrogate "
                            f"{ascii(text[exc.start])[1:-1]} (not valid Unicode)") from None
