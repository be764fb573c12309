"""Colours of the viewer, in one place so every layer and its legend agree.

All colours are RGB uint8 triples (what viser expects). The pheromone colour scale is a small
piecewise-linear approximation of a ColorBrewer ramp so the viewer does not need matplotlib;
the legend is drawn from the same stops, so what the legend shows is what the points show.
"""

from __future__ import annotations

import math

import numpy as np

Rgb = tuple[int, int, int]

GROUND: Rgb = (236, 236, 230)
BORDER: Rgb = (60, 60, 60)
OBSTACLE: Rgb = (92, 104, 122)
LINK: Rgb = (220, 30, 30)
MIDPOINT: Rgb = (200, 40, 40)
GRAPH_EDGE: Rgb = (170, 170, 170)
CELL_EDGE: Rgb = (70, 140, 210)
VISIBILITY: Rgb = (150, 90, 200)
GLOBAL_OPT: Rgb = (130, 50, 190)
START: Rgb = (30, 160, 60)
TARGET: Rgb = (200, 60, 30)
INVALID: Rgb = (255, 0, 200)

# Dijkstra teaching colours: N (tentative) pale blue, M (settled) navy, the node just moved
# gold; the predecessor tree light blue, the initial path strong blue. No colour of the colony
# (oranges, green) is reused here, so the two stages never look alike.
DIJKSTRA_N: Rgb = (165, 185, 215)
DIJKSTRA_M: Rgb = (25, 60, 140)
DIJKSTRA_M_DONE: Rgb = (120, 140, 185)
DIJKSTRA_CURRENT: Rgb = (255, 200, 0)
DIJKSTRA_TREE: Rgb = (90, 140, 220)
DIJKSTRA_TREE_DONE: Rgb = (170, 195, 235)
INITIAL_PATH: Rgb = (30, 90, 230)

# Ant tours from the iteration's shortest (dark orange) to its longest (pale peach): warm
# colours only, nothing grey or blue that could be read as Dijkstra's.
ANT_SHORT: Rgb = (230, 95, 0)
ANT_LONG: Rgb = (250, 215, 170)
ITER_BEST: Rgb = ANT_SHORT
BEST_PATH: Rgb = (20, 170, 60)
CORRIDOR_GHOST: Rgb = (185, 185, 215)
GRID_OPT: Rgb = (170, 120, 20)
RACE_B: Rgb = (0, 150, 200)
RACE_B_ITER: Rgb = (120, 200, 230)
# Editing (viewer/edit/view.py): the polygon being drawn, the selection, a drag's ghost, the
# robot's inflated obstacles (translucent, around the real ones).
DRAFT: Rgb = (255, 140, 0)
DRAFT_REFUSED: Rgb = INVALID
SELECTED: Rgb = (250, 190, 0)
GHOST: Rgb = (110, 110, 110)
INFLATED: Rgb = (120, 150, 200)

# (position in [0, 1], colour) stops of the pheromone scale ("YlOrRd"-like): little pheromone
# is pale and fades into the light ground, much is dark red, so the trail stands out.
HEAT_STOPS: tuple[tuple[float, Rgb], ...] = (
    (0.00, (255, 255, 204)),
    (0.25, (254, 217, 118)),
    (0.50, (253, 141, 60)),
    (0.75, (227, 26, 28)),
    (1.00, (128, 0, 38)),
)


_HEAT_X = np.array([s[0] for s in HEAT_STOPS])
_HEAT_RGB = np.array([s[1] for s in HEAT_STOPS], dtype=np.float64)


def heat(values: np.ndarray) -> np.ndarray:
    """Map values in [0, 1] to (N, 3) uint8 colours on the pheromone scale.

    Values outside [0, 1] (and NaN, treated as 0) are clamped, so a bad snapshot cannot make
    viser reject the colour array.
    """
    v = np.asarray(values, dtype=np.float64).ravel()
    v = np.clip(np.where(np.isfinite(v), v, 0.0), 0.0, 1.0)
    out = np.stack([np.interp(v, _HEAT_X, _HEAT_RGB[:, c]) for c in range(3)], axis=-1)
    return np.round(out).astype(np.uint8)


def blend(a: Rgb, b: Rgb, t: np.ndarray) -> np.ndarray:
    """Linear blend from colour ``a`` (t=0) to ``b`` (t=1) for each t: (N, 3) uint8."""
    t = np.asarray(t, dtype=np.float64).ravel()
    t = np.clip(np.where(np.isfinite(t), t, 1.0), 0.0, 1.0)
    ca = np.asarray(a, dtype=np.float64)
    cb = np.asarray(b, dtype=np.float64)
    return np.round(ca + (cb - ca) * t[:, None]).astype(np.uint8)


def css(rgb: Rgb) -> str:
    """CSS ``rgb(...)`` string for a colour (used by the HTML legends)."""
    return f"rgb({rgb[0]},{rgb[1]},{rgb[2]})"


def readable(v: float, top: float) -> str:
    """A number for a scale label: plain digits, and "0" for what is 0 at the scale of ``top``
    (pheromone evaporates towards 1e-9, which "1.5e-09" makes look like an error)."""
    if not math.isfinite(v):
        return "–"
    if v == 0 or abs(v) < 1e-3 * max(abs(top), 1e-300):
        return "0"
    digits = max(0, 2 - int(math.floor(math.log10(abs(v)))))
    return f"{v:,.{min(digits, 6)}f}"


def heat_legend_html(lo: float, hi: float, title: str = "pheromone τ on the candidate points"
                     ) -> str:
    """HTML for the pheromone colour bar, labelled with the current min and max intensity
    (and saying so when the colony has not run yet)."""
    stops = ", ".join(f"{css(c)} {int(p * 100)}%" for p, c in HEAT_STOPS)
    if math.isfinite(lo) and math.isfinite(hi):
        mid = readable((lo + hi) / 2.0, hi)
        labels = (f"<span>{readable(lo, hi)} (pale)</span><span>{mid}</span>"
                  f"<span>{readable(hi, hi)} (dark)</span>")
    else:
        labels = "<span>no pheromone yet: the colony has not run</span>"
    return (
        '<div style="font-size:0.8em;line-height:1.3">'
        f"<div>{title}</div>"
        f'<div style="height:10px;border-radius:3px;background:linear-gradient(90deg, {stops})">'
        "</div>"
        f'<div style="display:flex;justify-content:space-between">{labels}</div></div>'
    )


def swatch_legend_html(items: list[tuple[str, Rgb]]) -> str:
    """HTML for a list of coloured swatches with labels (the layer legend)."""
    rows = "".join(
        f'<div><span style="display:inline-block;width:14px;height:6px;margin-right:6px;'
        f'vertical-align:middle;background:{css(c)}"></span>{label}</div>'
        for label, c in items
    )
    return f'<div style="font-size:0.8em;line-height:1.4">{rows}</div>'
