"""The formats wing: scene files in and out, above the scene wing.

``detect`` (which format a file is; the standard library only), ``common`` (what the readers
share), the readers and writers ``geojson``, ``wkt``, ``rosmap`` (a ROS map_server map) with
``outlines`` (a map's blocked cells as polygons), ``write`` (a scene as a file), ``load``
(``load_scene``: read, dispatch by format, validate; the shipped scenes) and ``userscenes``
(the viewer's user scene directory). See docs/scene-format.md.

May import ``planner.scene``, ``planner.geometry``, ``planner.jsonfile`` and
``planner.atomic``; never the free space, the planners or the viewer. ``planner.scene``
never imports this wing. This file stays empty of imports (``antlink --help`` imports the
light modules of the wing without numpy).
"""
