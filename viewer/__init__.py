"""antlink's viser viewer (``antlink serve``)."""
