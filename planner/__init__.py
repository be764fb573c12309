"""antlink's planner core: scenes, MAKLINK free space, Dijkstra, exact references, ant colony.

Pure algorithms; nothing here imports the viewer.
"""

__all__ = ["__version__"]
from planner._version import __version__
