"""Plan a path on the paper's scene and write it for a robot (docs/api.md).

Runs from any directory with antlink installed (``pip install antlink``): the scene is a
shipped one, found by name, and the files go into the current directory.

    python plan_path.py
"""

import planner

result = planner.plan("paper")  # a shipped scene's name, a scene file, or a planner.Scene
print(f"colony   {result.length:.4f}")
print(f"Dijkstra {result.dijkstra_length:.4f}")
print(f"global   {result.optimum.global_length:.4f}")
print(f"{len(result.path)} points from S {result.start} to T {result.target}")

for name in ("path.csv", "path.geojson", "path.yaml"):  # by extension: CSV, GeoJSON, nav_msgs
    print("wrote", result.save(name))
