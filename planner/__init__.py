"""antlink's planner core: scenes, MAKLINK free space, Dijkstra, exact references, ant colony.

Pure algorithms; nothing here imports the viewer.
"""

__all__ = ["__version__"]
__version__ = "0.1.0"
