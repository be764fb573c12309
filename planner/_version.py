"""The package's version, in one place: pyproject.toml reads it (``[tool.setuptools.dynamic]``)
and ``planner.__version__`` / ``antlink --version`` show it."""

__version__ = "0.2.0"
