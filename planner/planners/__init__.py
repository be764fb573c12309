"""The baseline planners students compare the colony against (issue 20): grid A* / Theta*,
OMPL's sampling planners (optional extra), the exact visibility-graph planner, each behind the
same problem/planner interface as the colony.

The family sits beside the colony: it may import the scene, formats, free-space and search
floors, never the runs, study, cli or viewer above it. Empty until the baselines land.
"""
