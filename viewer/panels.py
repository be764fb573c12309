"""The GUI of one session, generated where it can be from declarations.

Every colony control comes from ``planner.colony.params.COLONY_PARAMS`` (so a new parameter shows up
in the browser without touching this file), every layer checkbox from ``drawing.LAYERS``.

Callbacks here never plan, step or draw: they only record a request with the callbacks the
panels are given (:data:`viewer.requests.Record`; the panels never see the session), which the
session's worker thread serves. That keeps viser's 32 callback threads free, makes slider drags
coalesce (latest value wins), and leaves one writer per session.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import viser

from planner.colony.params import COLONY_PARAMS, Param
from planner.runs.lessons import LESSONS
from viewer import downloads, stats
from viewer.draw import colors
from viewer.draw.layers import LAYERS
from viewer.edit.panel import EditPanel
from viewer.requests import Press, Record

GRID_OPTIONS: tuple[str, ...] = ("paper", "5", "11", "21", "41", "101")
"""Lambda grids offered in the dropdown ("paper" = {0.1, ..., 1.0}, N = N evenly spaced)."""

SPEED_MAX = 240

LABELS: dict[str, str] = {
    "variant": "variant", "ants": "m: ants", "iterations": "Nc: iterations",
    "alpha": "α: pheromone weight", "beta": "β: distance weight", "rho": "ρ: evaporation",
    "q": "Q: deposit", "tau0": "τ0: initial pheromone", "local_rate": "λ: local evaporation",
    "delta": "δ: greedy share q0", "mu0": "μ0: A* weight", "epsilon": "ε: obstacle weight",
    "global_update": "global update rule", "global_floor": "global update floor",
    "restart": "restart on stagnation", "grid": "points per link", "refine": "refine the grid",
    "seed": "seed",
}
"""Control labels: the paper's symbol and what it does (the declaration's label is the bare
symbol, which means nothing to a class)."""


def grid_to_gui(value: Any) -> str:
    """The dropdown string for a grid parameter value."""
    return str(value)


def grid_from_gui(text: str) -> int | str:
    """The grid parameter value for a dropdown string ("paper" or an int)."""
    return text if text == "paper" else int(text)


def param_label(p: Param) -> str:
    """The label of a parameter's control."""
    return LABELS.get(p.name) or p.label or p.name


def param_control(gui: Any, p: Param, value: Any) -> Any:
    """Create the control for one declared parameter with its current ``value``.

    int/float become sliders over the viewer's range (huge ranges such as the seed or the
    iteration budget become number inputs: a slider over 0..2^32 is unusable), choice a
    dropdown, bool a checkbox, grid a dropdown of common grids plus the current one.
    """
    label = param_label(p)
    hint = f"{p.name}: {p.help}"
    if p.kind == "choice":
        return gui.add_dropdown(label, tuple(str(c) for c in p.choices), initial_value=str(value),
                                hint=hint)
    if p.kind == "bool":
        return gui.add_checkbox(label, bool(value), hint=hint)
    if p.kind == "grid":
        options = list(GRID_OPTIONS)
        if grid_to_gui(value) not in options:
            options.append(grid_to_gui(value))
        return gui.add_dropdown(label, tuple(options), initial_value=grid_to_gui(value),
                                hint=hint)
    top = p.hi if p.viewer_hi is None else p.viewer_hi  # the viewer's own range
    assert p.lo is not None and top is not None  # a numeric parameter has a range
    if p.kind == "int":
        lo, hi, step = int(p.lo), int(top), int(p.step or 1)
        if hi - lo > 2000:
            return gui.add_number(label, int(value), min=lo, max=hi, step=step, hint=hint)
        return gui.add_slider(label, lo, hi, step, int(value), hint=hint)
    flo, fhi, fstep = float(p.lo), float(top), float(p.step or 0.01)
    if (fhi - flo) / fstep > 5000:
        return gui.add_number(label, float(value), min=flo, max=fhi, step=fstep, hint=hint)
    return gui.add_slider(label, flo, fhi, fstep, float(value), hint=hint)


def control_value(p: Param, raw: Any) -> Any:
    """Convert what a control holds into the parameter's value type (may raise ValueError)."""
    if p.kind == "grid":
        return grid_from_gui(str(raw))
    if p.kind == "int":
        f = float(raw)
        if not np.isfinite(f) or abs(f) > 2.0**53:
            raise ValueError(f"{p.name}={raw!r:.40}: expected an integer")
        return int(round(f))
    if p.kind == "float":
        return float(raw)
    if p.kind == "bool":
        return bool(raw)
    return str(raw)


def help_markdown() -> str:
    """A table of every parameter's label and help (help readable without hovering)."""
    rows = "\n".join(f"| {param_label(p)} | {p.help} |" for p in COLONY_PARAMS)
    return "| control | meaning |\n|---|---|\n" + rows


def layer_legend_html() -> str:
    """What each colour of the scene means."""
    return colors.swatch_legend_html([
        ("free link line (V1, V2, … at midpoints)", colors.LINK),
        ("Dijkstra N: tentative", colors.DIJKSTRA_N),
        ("Dijkstra M: settled", colors.DIJKSTRA_M),
        ("Dijkstra: current node", colors.DIJKSTRA_CURRENT),
        ("Dijkstra: predecessor tree", colors.DIJKSTRA_TREE),
        ("initial path (Dijkstra)", colors.INITIAL_PATH),
        ("ant tours (short → long)", colors.ANT_SHORT),
        ("", colors.ANT_LONG),
        ("best so far", colors.BEST_PATH),
        ("corridor optimum (revealed)", colors.CORRIDOR_GHOST),
        ("global optimum (revealed)", colors.GLOBAL_OPT),
    ])


class Panels:
    """Handles of every control of one session's GUI (``server.gui`` or ``client.gui``)."""

    def __init__(self, gui: Any, record: Record, press: Press, *, scene_names: list[str],
                 scene_name: str, params: Any, speed: int, visible_layers: dict[str, bool],
                 shared: bool, bounds: tuple[float, float, float, float]) -> None:
        self.gui = gui
        self.record = record
        self.params: dict[str, Any] = {}
        self.status = [gui.add_markdown("loading")]  # above the tabs: seen from every tab
        self.legends: list[Any] = []
        tabs = gui.add_tab_group()
        with tabs.add_tab("Run", viser.Icon.PLAYER_PLAY):
            self._run_tab(speed, params)
        with tabs.add_tab("Parameters", viser.Icon.ADJUSTMENTS):
            gui.add_markdown("Changes apply from the next iteration; *variant, m, Nc, points "
                             "per link, refine, seed* restart the colony.")
            self.lane = gui.add_dropdown("colony being edited", ("A", "B"), initial_value="A",
                                         hint="in a race: whose parameters these controls show",
                                         visible=False)
            for p in COLONY_PARAMS:
                handle = param_control(gui, p, getattr(params, p.name))
                self.params[p.name] = handle
                handle.on_update(self._param_cb(p))
            with gui.add_folder("What the parameters mean", expand_by_default=False):
                gui.add_markdown(help_markdown())
        with tabs.add_tab("Scene", viser.Icon.MAP):
            self._scene_tab(scene_names, scene_name, visible_layers, shared, bounds)
        with tabs.add_tab("Edit", viser.Icon.PENCIL):
            self.edit = EditPanel(gui, record, press)
        self._wire()

    def _run_tab(self, speed: int, params: Any) -> None:
        gui = self.gui
        with gui.add_folder("Lesson: the paper's figures", expand_by_default=False):
            self.lesson = gui.add_dropdown("lesson", ("off", *LESSONS), initial_value="off",
                                           hint="walk through the paper's Fig. 1-4")
            self.lesson_prev = gui.add_button("Previous figure", icon=viser.Icon.ARROW_LEFT)
            self.lesson_next = gui.add_button("Next figure", icon=viser.Icon.ARROW_RIGHT)
            self.caption = gui.add_markdown("")
        with gui.add_folder("Controls"):
            self.play = gui.add_button("Play", icon=viser.Icon.PLAYER_PLAY, color="green")
            self.pause = gui.add_button("Pause", icon=viser.Icon.PLAYER_PAUSE)
            self.step = gui.add_button("Step", icon=viser.Icon.PLAYER_TRACK_NEXT,
                                       hint="one Dijkstra step or one colony iteration")
            self.reset = gui.add_button("Reset", icon=viser.Icon.REFRESH,
                                        hint="back to the start of the Dijkstra search")
            self.speed = gui.add_slider("speed (iterations/s)", 1, SPEED_MAX, 1, speed,
                                        hint="colony iterations per second")
            self.unlimited = gui.add_checkbox("unlimited speed", False,
                                              hint="step as fast as the machine allows")
            self.animate = gui.add_checkbox("animate Dijkstra", True,
                                            hint="one step per node moved from N to M")
            self.timeline = gui.add_slider(
                "replay iteration (0 = live)", 0, max(1, int(params.iterations)), 1, 0,
                hint="go back to any past iteration of this run (pauses); Play resumes live")
            self.race = gui.add_checkbox(
                "Race: A classic vs B improved", False,
                hint="two colonies, same scene and seed, stepping together; set each one's "
                     "parameters on the Parameters tab")
            self.reveal = gui.add_checkbox(
                "Reveal optimum", False,
                hint="show the exact grid, corridor and global optima (ghosts, plot lines, rows)")
        with gui.add_folder("Convergence"):
            self.plot = stats.add_plot(gui, int(params.iterations))
        with gui.add_folder("Stats"):
            self.stats = gui.add_markdown("")
        with gui.add_folder("Dijkstra: the sets M and N"):
            self.sets = gui.add_markdown("")
        with gui.add_folder("Probability inspector", expand_by_default=False):
            self.inspect = gui.add_dropdown(
                "link", ("off",), initial_value="off",
                hint="a link the route crosses: the chances of each of its points, live")
            self.inspector = gui.add_markdown("Pick a link to see how the next ant chooses.")
        with gui.add_folder("Legend", expand_by_default=False):
            self.legends.append(gui.add_html(colors.heat_legend_html(float("nan"),
                                                                     float("nan"))))
            gui.add_html(layer_legend_html())

    def _scene_tab(self, scene_names: list[str], scene_name: str,
                   visible_layers: dict[str, bool], shared: bool,
                   bounds: tuple[float, float, float, float]) -> None:
        gui = self.gui
        self.scene = gui.add_dropdown("scene", tuple(scene_names), initial_value=scene_name)
        self.description = gui.add_markdown("")
        self.view = gui.add_button_group("view", ("3D", "2D"))
        xmin, ymin, xmax, ymax = (float(v) for v in bounds)
        step = 10.0 ** np.floor(np.log10(max(xmax - xmin, ymax - ymin) / 2000.0))
        with gui.add_folder("Start and target"):
            self.ends: dict[str, Any] = {}
            for key in ("S", "T"):
                self.ends[key] = gui.add_vector2(
                    f"{key} (x, y)", (xmin, ymin), min=(xmin, ymin), max=(xmax, ymax),
                    step=float(step), hint=f"type the position of {key}; or drag its gizmo")
            self.place = {key: gui.add_button(f"Place {key} by clicking the ground",
                                              icon=viser.Icon.POINTER,
                                              hint=f"the next click on the field moves {key}")
                          for key in ("S", "T")}
            gui.add_markdown("Or drag **S** and **T** with their gizmos.")
        with gui.add_folder("Layers"):
            self.layers: dict[str, Any] = {}
            for key, label in LAYERS.items():
                cb = gui.add_checkbox(label, visible_layers.get(key, True))
                self.layers[key] = cb
                cb.on_update(self._layer_cb(key))
        with gui.add_folder("Legend"):
            self.legends.append(gui.add_html(colors.heat_legend_html(float("nan"),
                                                                     float("nan"))))
            gui.add_html(layer_legend_html())
        self.export = gui.add_button("Export JSON", icon=viser.Icon.DOWNLOAD,
                                     hint="a scene file (antlink solve reopens it) with the "
                                          "parameters and results under \"results\"")
        self._path_downloads()
        if shared:
            gui.add_markdown("*Shared session: every tab sees and drives it.*")

    def _path_downloads(self) -> None:
        """The "Download path" folder: a path picker and one button per file format
        (viewer/downloads.py serves them)."""
        gui = self.gui
        with gui.add_folder("Download path"):
            self.path_which = gui.add_dropdown(
                "path", tuple(downloads.PATHS), initial_value=next(iter(downloads.PATHS)),
                hint="the colony's best path so far, the Dijkstra route or the exact global "
                     "optimum, without repeated points")
            self.path_download = gui.add_button_group("download", tuple(downloads.FORMATS))
            gui.add_markdown("CSV (x,y rows), a GeoJSON LineString, or a ROS nav_msgs/Path "
                             "(YAML): the files of `antlink solve --path-out`.")
        self.path_download.on_click(self._path_cb())

    def _path_cb(self) -> Callable[[Any], None]:
        def cb(event: Any) -> None:
            self.record("path_download", (self.path_which.value, event.target.value),
                        event.client)
        return cb

    def _wire(self) -> None:
        self.play.on_click(self._simple("play"))
        self.pause.on_click(self._simple("pause"))
        self.step.on_click(self._simple("step"))
        self.reset.on_click(self._simple("reset"))
        self.export.on_click(self._simple("export"))
        self.speed.on_update(self._value_cb("speed"))
        self.unlimited.on_update(self._value_cb("unlimited"))
        self.animate.on_update(self._value_cb("animate"))
        self.reveal.on_update(self._value_cb("reveal"))
        self.race.on_update(self._value_cb("race"))
        self.lesson.on_update(self._value_cb("lesson"))
        self.lesson_prev.on_click(self._simple("lesson_prev"))
        self.lesson_next.on_click(self._simple("lesson_next"))
        self.timeline.on_update(self._value_cb("seek"))
        self.inspect.on_update(self._value_cb("inspect"))
        self.lane.on_update(self._value_cb("lane"))
        self.scene.on_update(self._value_cb("scene"))
        self.view.on_click(self._value_cb("view"))
        for key, field in self.ends.items():
            field.on_update(self._end_cb(key))
        for key, button in self.place.items():
            button.on_click(self._place_cb(key))

    # Callback factories: each returns a tiny function that records a request.
    def _simple(self, kind: str) -> Callable[[Any], None]:
        def cb(event: Any) -> None:
            self.record(kind, None, event.client)
        return cb

    def _value_cb(self, kind: str) -> Callable[[Any], None]:
        def cb(event: Any) -> None:
            self.record(kind, event.target.value, event.client)
        return cb

    def _param_cb(self, p: Param) -> Callable[[Any], None]:
        def cb(event: Any) -> None:
            self.record("param", (p.name, event.target.value), event.client)
        return cb

    def _layer_cb(self, key: str) -> Callable[[Any], None]:
        def cb(event: Any) -> None:
            self.record("layer", (key, bool(event.target.value)), event.client)
        return cb

    def _end_cb(self, key: str) -> Callable[[Any], None]:
        def cb(event: Any) -> None:
            self.record("move", (key, tuple(event.target.value), True), event.client)
        return cb

    def _place_cb(self, key: str) -> Callable[[Any], None]:
        def cb(event: Any) -> None:
            self.record("place", key, event.client)
        return cb

    # Writes from the worker.
    def show_params(self, params: Any) -> None:
        """Put every control back to ``params`` (after a refused or clamped change)."""
        for p in COLONY_PARAMS:
            handle = self.params[p.name]
            value = getattr(params, p.name)
            shown = grid_to_gui(value) if p.kind == "grid" else value
            if p.kind == "choice":
                shown = str(value)
            if p.kind == "grid" and shown not in handle.options:
                handle.options = tuple(handle.options) + (shown,)
            if handle.value != shown:
                handle.value = shown

    def show_links(self, names: list[str]) -> None:
        """The inspector's choices: the links of the current route (off when it has gone)."""
        options = ("off", *names)
        if tuple(self.inspect.options) != options:
            keep = self.inspect.value if self.inspect.value in options else "off"
            self.inspect.options = options
            self.inspect.value = keep

    def show_endpoints(self, start: tuple[float, float], target: tuple[float, float]) -> None:
        """Show S and T in their number fields."""
        for key, xy in (("S", start), ("T", target)):
            value = (float(xy[0]), float(xy[1]))
            if tuple(self.ends[key].value) != value:
                self.ends[key].value = value

    def show_choices(self, choices: list[str], value: str) -> None:
        """The scene picker's entries (user scenes come and go) and the one shown."""
        options = tuple(choices) if value in choices else (*choices, value)
        if tuple(self.scene.options) != options:
            self.scene.options = options
        if self.scene.value != value:
            self.scene.value = value

    def show_scene(self, scene: Any, visible: dict[str, bool], entry: str | None = None) -> None:
        """A new scene: its picker entry, description, the S/T fields' range, the layer boxes."""
        label = entry or scene.name
        if label not in self.scene.options:
            self.scene.options = (*self.scene.options, label)
        if self.scene.value != label:
            self.scene.value = label
        self.description.content = f"*{scene.description}*" if scene.description else ""
        xmin, ymin, xmax, ymax = (float(v) for v in scene.bounds)
        for field in self.ends.values():
            field.min = (xmin, ymin)
            field.max = (xmax, ymax)
        for key, box in self.layers.items():  # build_scene may change defaults
            if box.value != visible[key]:
                box.value = visible[key]
