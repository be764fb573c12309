"""Only the package list lives here; everything else is in pyproject.toml.

The packages are discovered (every subpackage of planner/ and viewer/, e.g. planner.formats),
plus the shipped scenes: the folder scenes/ installs as the package ``antlink_scenes``
(pyproject.toml's package-dir). pyproject.toml's ``packages.find`` cannot do both: it only
finds packages by their folder names, and a ``packages`` key there would replace this list.
"""

from setuptools import find_packages, setup

setup(packages=[*find_packages(include=["planner", "planner.*", "viewer", "viewer.*"]),
                "antlink_scenes"])
