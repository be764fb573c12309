"""Generate the large/random shipped scenes and sanity-check every scene file.

Usage::

    python benchmarks/make_scenes.py            # (re)write scenes/forest.json, then check all
    python benchmarks/make_scenes.py --check    # only check scenes/*.json

The generator is deterministic: it draws everything from ``numpy.random.default_rng(SEED)``,
so running it twice writes byte-identical files.

The check is an independent shapely re-statement of the rules in ``docs/scene-format.md``
(it does not import ``planner``), plus two properties the loader does not demand but every
shipped scene should have: start and target lie strictly in free space, and they lie in the same
connected free region, so a path exists.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from itertools import combinations
from pathlib import Path

import numpy as np
import shapely
from shapely.geometry import LineString, Point, Polygon, box
from shapely.ops import polygonize, unary_union

SCENES = Path(__file__).resolve().parent.parent / "scenes"

FOREST_SEED = 20260612
FOREST_COUNT = 120
FOREST_CLEARANCE = 2.0  # minimum distance between two obstacles, and obstacle to wall
FOREST_ENDPOINT_CLEARANCE = 6.0  # minimum distance from start / target to any obstacle


# --------------------------------------------------------------------------------------------
# writing


def _num(v: float) -> str:
    v = float(v)
    if v == int(v) and abs(v) < 1e15:
        return str(int(v))
    return repr(round(v, 6))


def _pt(p) -> str:
    return f"[{_num(p[0])}, {_num(p[1])}]"


def dumps_scene(scene: dict) -> str:
    """JSON text with one obstacle (and one link) per line, keys in the documented order."""
    lines = ["{"]
    lines.append(f'  "name": {json.dumps(scene["name"])},')
    lines.append(f'  "description": {json.dumps(scene["description"])},')
    lines.append(f'  "bounds": [{", ".join(_num(b) for b in scene["bounds"])}],')
    obs = ",\n".join("    [" + ", ".join(_pt(p) for p in poly) + "]" for poly in scene["obstacles"])
    lines.append('  "obstacles": [\n' + obs + "\n  ],")
    tail = [f'  "start": {_pt(scene["start"])}', f'  "target": {_pt(scene["target"])}']
    if "links" in scene:
        links = ",\n".join(f"    [{_pt(a)}, {_pt(b)}]" for a, b in scene["links"])
        tail.append('  "links": [\n' + links + "\n  ]")
    lines.append(",\n".join(tail))
    lines.append("}")
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------------------------
# forest generator


def _random_convex(rng: np.random.Generator, cx: float, cy: float) -> list[list[float]]:
    """A small convex polygon around (cx, cy): 3..7 points on a jittered ellipse, hulled."""
    while True:
        n = int(rng.integers(3, 8))
        ang = np.sort(rng.uniform(0.0, 2.0 * np.pi, n))
        # keep angular gaps reasonable so polygons are not slivers
        gaps = np.diff(np.concatenate([ang, ang[:1] + 2.0 * np.pi]))
        if gaps.max() > np.pi * 0.9:
            continue
        rx, ry = rng.uniform(2.5, 6.5, 2)
        rot = rng.uniform(0.0, np.pi)
        r = rng.uniform(0.8, 1.0, n)
        x = r * rx * np.cos(ang)
        y = r * ry * np.sin(ang)
        xs = cx + x * math.cos(rot) - y * math.sin(rot)
        ys = cy + x * math.sin(rot) + y * math.cos(rot)
        pts = [[round(float(a), 2), round(float(b), 2)] for a, b in zip(xs, ys)]
        hull = Polygon(pts).convex_hull
        if not isinstance(hull, Polygon) or hull.area < 4.0:
            continue
        ring = [list(p) for p in hull.exterior.coords[:-1]]
        if len(ring) < 3 or not _well_formed(ring, min_edge=0.8, min_turn=0.05):
            continue
        return ring


def make_forest(seed: int = FOREST_SEED, count: int = FOREST_COUNT) -> dict:
    rng = np.random.default_rng(seed)
    start, target = (8.0, 8.0), (192.0, 192.0)
    field = box(0.0, 0.0, 200.0, 200.0)
    inner = field.buffer(-FOREST_CLEARANCE)
    placed: list[Polygon] = []
    rings: list[list[list[float]]] = []
    tries = 0
    while len(placed) < count:
        tries += 1
        if tries > 200_000:
            raise RuntimeError("forest: could not place enough obstacles")
        cx, cy = rng.uniform(6.0, 194.0, 2)
        ring = _random_convex(rng, float(cx), float(cy))
        poly = Polygon(ring)
        if not inner.contains(poly):
            continue
        if poly.distance(Point(start)) < FOREST_ENDPOINT_CLEARANCE:
            continue
        if poly.distance(Point(target)) < FOREST_ENDPOINT_CLEARANCE:
            continue
        if any(poly.distance(q) < FOREST_CLEARANCE for q in placed):
            continue
        placed.append(poly)
        rings.append(ring)
    # stable, readable order: bottom-to-top rows of 20 m, left to right inside a row
    order = sorted(range(len(rings)), key=lambda i: (int(placed[i].centroid.y // 20),
                                                      placed[i].centroid.x))
    return {
        "name": "forest",
        "description": (
            f"{count} small random convex obstacles scattered over the field with at least "
            f"{FOREST_CLEARANCE:g} m clearance between any two (and from the walls); many "
            "near-equal routes make it a stress test for the automatic links, Dijkstra and the "
            f"colony. Generated by benchmarks/make_scenes.py with numpy seed {seed}."
        ),
        "bounds": [0, 0, 200, 200],
        "obstacles": [rings[i] for i in order],
        "start": list(start),
        "target": list(target),
    }


def make_big_forest(count: int, seed: int = FOREST_SEED) -> dict:
    """``count`` random convex obstacles, one per cell of a jittered 20 m grid.

    The field's side grows with sqrt(count), so the density (and the clearance of at least
    2 m between obstacles) stays that of the shipped forest at any size, and generating costs
    linear time: no pairwise placement tests. Start and target sit in the free corner cells.
    """
    rng = np.random.default_rng(seed)
    cell = 20.0
    k = int(math.ceil(math.sqrt(count + 2)))
    side = k * cell
    free = {0, k * k - 1}  # the start's and the target's cells
    slots = np.array([i for i in range(k * k) if i not in free])
    chosen = np.sort(rng.choice(slots, size=count, replace=False))
    rings = []
    for idx in chosen.tolist():
        i, j = divmod(idx, k)
        # The polygon reaches 6.5 m from its centre; the centre stays 7.5 m inside its cell.
        cx, cy = (np.array([i, j]) + 0.5) * cell + rng.uniform(-2.5, 2.5, 2)
        rings.append(_random_convex(rng, float(cx), float(cy)))
    return {
        "name": f"forest-{count}",
        "description": f"{count} random convex obstacles on a jittered {cell:g} m grid "
                       f"(benchmarks/make_scenes.py make_big_forest, seed {seed})",
        "bounds": [0, 0, side, side],
        "obstacles": rings,
        "start": [cell / 2, cell / 2],
        "target": [side - cell / 2, side - cell / 2],
    }


def make_star(vertices: int, seed: int = FOREST_SEED) -> dict:
    """One star-shaped polygon with ``vertices`` vertices (every other one a reflex notch)
    in a 200 m field: a single big concave obstacle with a pocket at every notch."""
    rng = np.random.default_rng(seed)
    ang = 2.0 * np.pi * np.arange(vertices) / vertices
    r = np.where(np.arange(vertices) % 2 == 0, rng.uniform(70.0, 80.0, vertices),
                 rng.uniform(55.0, 65.0, vertices))
    ring = [[round(100.0 + float(a), 6), round(100.0 + float(b), 6)]
            for a, b in zip(r * np.cos(ang), r * np.sin(ang))]
    return {
        "name": f"star-{vertices}",
        "description": f"one star polygon with {vertices} vertices (benchmarks/make_scenes.py "
                       f"make_star, seed {seed})",
        "bounds": [0, 0, 200, 200],
        "obstacles": [ring],
        "start": [5.0, 5.0],
        "target": [195.0, 195.0],
    }


def make_circle(vertices: int) -> dict:
    """One regular polygon of ``vertices`` vertices, radius 60 m, in a 200 m field: the
    hardest shape for the link model (every vertex's free angle is just over 180 degrees, so
    every vertex needs a link line)."""
    return _radial(vertices, lambda ang: np.full_like(ang, 60.0), "circle",
                   f"a regular {vertices}-gon of radius 60 m")


def make_wavy(vertices: int) -> dict:
    """One wavy polygon r = 60 + 15 sin(5 theta) with ``vertices`` vertices in a 200 m field:
    five smooth lobes, long convex and concave runs."""
    return _radial(vertices, lambda ang: 60.0 + 15.0 * np.sin(5.0 * ang), "wavy",
                   f"a wavy polygon r = 60 + 15 sin 5t with {vertices} vertices")


def _radial(vertices: int, radius, kind: str, what: str) -> dict:  # noqa: ANN001
    ang = 2.0 * np.pi * np.arange(vertices) / vertices
    r = radius(ang)
    ring = [[round(100.0 + float(a), 6), round(100.0 + float(b), 6)]
            for a, b in zip(r * np.cos(ang), r * np.sin(ang))]
    return {
        "name": f"{kind}-{vertices}",
        "description": f"{what} (benchmarks/make_scenes.py make_{kind})",
        "bounds": [0, 0, 200, 200],
        "obstacles": [ring],
        "start": [5.0, 5.0],
        "target": [195.0, 195.0],
    }


# --------------------------------------------------------------------------------------------
# checking


def _well_formed(ring, min_edge: float = 1e-9, min_turn: float = 1e-12) -> bool:
    n = len(ring)
    for i in range(n):
        a, b, c = np.asarray(ring[i - 1]), np.asarray(ring[i]), np.asarray(ring[(i + 1) % n])
        if np.linalg.norm(b - a) < min_edge:
            return False
        u, v = b - a, c - b
        cross = u[0] * v[1] - u[1] * v[0]
        if abs(cross) <= min_turn * np.linalg.norm(u) * np.linalg.norm(v):
            return False
    return True


def _collinear_vertices(ring) -> list[int]:
    out = []
    n = len(ring)
    for i in range(n):
        a, b, c = ring[i - 1], ring[i], ring[(i + 1) % n]
        cross = (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0])
        if cross == 0:
            out.append(i)
    return out


def _is_point(p) -> bool:
    return (isinstance(p, list) and len(p) == 2
            and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                    and math.isfinite(v) for v in p))


def _point_touches(geom) -> bool:
    """True when an intersection contains a point component (a zero-width gap)."""
    if geom.is_empty:
        return False
    parts = getattr(geom, "geoms", [geom])
    for g in parts:
        if g.geom_type == "Point":
            return True
        if g.geom_type in ("MultiPoint", "GeometryCollection", "MultiLineString"):
            if _point_touches(g):
                return True
    return False


def check_scene(data: dict, src: str) -> list[str]:
    """Return a list of problems (empty when the scene is fine)."""
    errs: list[str] = []
    for key, typ in (("name", str), ("description", str), ("bounds", list),
                     ("obstacles", list), ("start", list), ("target", list)):
        if not isinstance(data.get(key), typ):
            errs.append(f"{src}: field {key!r} missing or not {typ.__name__}")
    if errs:
        return errs
    extra = set(data) - {"name", "description", "bounds", "obstacles", "start", "target", "links"}
    if extra:
        errs.append(f"{src}: unknown fields {sorted(extra)}")
    if Path(src).stem != data["name"]:
        errs.append(f"{src}: name {data['name']!r} differs from the file name")
    xmin, ymin, xmax, ymax = data["bounds"]
    field = box(xmin, ymin, xmax, ymax)
    polys = []
    for i, ring in enumerate(data["obstacles"], 1):
        if not isinstance(ring, list) or len(ring) < 3 or not all(_is_point(p) for p in ring):
            errs.append(f"{src}: obstacle {i}: needs >= 3 finite [x, y] vertices")
            continue
        if len({tuple(p) for p in ring}) != len(ring):
            errs.append(f"{src}: obstacle {i}: repeated vertex")
        poly = Polygon(ring)
        if not poly.is_valid or poly.area <= 0:
            errs.append(f"{src}: obstacle {i}: invalid ({shapely.is_valid_reason(poly)})")
            continue
        if not field.covers(poly):
            errs.append(f"{src}: obstacle {i}: leaves the bounds")
        polys.append((i, poly))
    for (i, p), (j, q) in combinations(polys, 2):
        if p.intersection(q).area > 0 or p.relate_pattern(q, "T********"):
            errs.append(f"{src}: obstacles {i} and {j} overlap")
        elif p.touches(q) and _point_touches(p.intersection(q)):
            errs.append(f"{src}: obstacles {i} and {j} touch at a single point")
    union = unary_union([p for _, p in polys])
    free = field.difference(union)
    for key in ("start", "target"):
        pt = Point(data[key])
        if not field.contains(pt):
            errs.append(f"{src}: {key} outside the bounds (or on a wall)")
        if union.intersects(pt):
            errs.append(f"{src}: {key} inside or on an obstacle")
    comps = list(getattr(free, "geoms", [free]))
    s_comp = [k for k, c in enumerate(comps) if c.covers(Point(data["start"]))]
    t_comp = [k for k, c in enumerate(comps) if c.covers(Point(data["target"]))]
    if not set(s_comp) & set(t_comp):
        errs.append(f"{src}: start and target are in different free regions (no path)")
    if "links" in data:
        errs += _check_links(data, src, field, union)
    return errs


def _check_links(data, src, field, union) -> list[str]:
    errs = []
    segs = []
    for k, link in enumerate(data["links"], 1):
        if not (isinstance(link, list) and len(link) == 2 and all(_is_point(p) for p in link)):
            errs.append(f"{src}: link {k}: needs two [x, y] ends")
            continue
        seg = LineString(link)
        if seg.length == 0 or not field.covers(seg):
            errs.append(f"{src}: link {k}: zero length or leaves the bounds")
        if seg.intersection(union).length > 1e-9 or union.buffer(-1e-9).intersects(seg):
            errs.append(f"{src}: link {k}: crosses an obstacle")
        segs.append((k, seg))
    for (i, a), (j, b) in combinations(segs, 2):
        x = a.intersection(b)
        if x.is_empty:
            continue
        ends = [Point(c) for c in list(a.coords) + list(b.coords)]
        shared_end = x.geom_type == "Point" and any(x.equals(e) for e in ends) and not (
            a.relate_pattern(b, "0********"))
        if not shared_end:
            errs.append(f"{src}: links {i} and {j} cross")
    # convex cells: polygonize walls + obstacle boundaries + links
    lines = [field.exterior] + [s for _, s in segs]
    lines += [g.exterior for g in getattr(union, "geoms", [union])]
    cells = [c for c in polygonize(unary_union(lines)) if not union.buffer(1e-9).contains(c)]
    for c in cells:
        if c.convex_hull.area - c.area > 1e-6:
            errs.append(f"{src}: free cell around {c.representative_point().coords[0]} "
                        "is not convex")
    return errs


def cell_count(data: dict) -> int:
    field = box(*data["bounds"])
    union = unary_union([Polygon(r) for r in data["obstacles"]])
    lines = [field.exterior] + [LineString(lk) for lk in data["links"]]
    lines += [g.exterior for g in getattr(union, "geoms", [union])]
    return sum(1 for c in polygonize(unary_union(lines)) if not union.buffer(1e-9).contains(c))


def check_all() -> int:
    bad = 0
    for path in sorted(SCENES.glob("*.json")):
        try:
            data = json.loads(path.read_text())
        except json.JSONDecodeError as e:
            print(f"{path.name}: invalid JSON: {e}")
            bad += 1
            continue
        errs = check_scene(data, path.name)
        coll = {i + 1: _collinear_vertices(r) for i, r in enumerate(data.get("obstacles", []))}
        coll = {i: v for i, v in coll.items() if v}
        info = f"{len(data['obstacles'])} obstacles"
        if "links" in data:
            info += f", {len(data['links'])} explicit links, {cell_count(data)} cells"
        if coll:
            info += f", collinear vertices (obstacle: 0-based vertex) {coll}"
        print(f"{'FAIL' if errs else 'ok  '} {path.name}: {info}")
        for e in errs:
            print("     " + e)
        bad += bool(errs)
    return bad


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="only check scenes/*.json")
    args = ap.parse_args(argv)
    if not args.check:
        forest = make_forest()
        (SCENES / "forest.json").write_text(dumps_scene(forest))
        print(f"wrote {SCENES / 'forest.json'} ({len(forest['obstacles'])} obstacles)")
    return 1 if check_all() else 0


if __name__ == "__main__":
    sys.exit(main())
