"""Figures without pyplot: no global backend is chosen and no figure is kept alive.

Every figure myodrive writes is made by :func:`subplots` (a :class:`matplotlib.figure.Figure`
with its own canvas) and written with ``fig.savefig(path)``, so importing myodrive never
switches the user's matplotlib backend (an interactive session keeps its own) and a long
run does not accumulate open figures.
"""

from __future__ import annotations

from typing import Any

from matplotlib.figure import Figure


def subplots(nrows: int = 1, ncols: int = 1, **options: Any) -> tuple[Figure, Any]:
    """A new figure and its axes, as ``pyplot.subplots`` returns them.

    ``figsize`` [in] goes to the figure; the other options (``sharex``, ...) to the axes.
    """
    figure = Figure(figsize=options.pop("figsize", None))
    axes = figure.subplots(nrows, ncols, **options)
    return figure, axes
