"""A system as a picture: its blocks (controller above, plant below, in run order, each
with its rate) and the signals between them."""

from __future__ import annotations

from collections import defaultdict
from fractions import Fraction
from pathlib import Path

from matplotlib.patches import FancyArrowPatch, FancyBboxPatch

from myodrive.blocks.system import OUTSIDE, Port, System
from myodrive.figure import subplots

COLOURS = {"controller": "#d8e8f8", "plant": "#f8e4cc", OUTSIDE: "#e4e4e4"}


def _rate(period: Fraction | str) -> str:
    hz = 1 / Fraction(period)
    return f"{float(hz) / 1000:g} kHz" if hz >= 1000 else f"{float(hz):g} Hz"


def draw(system: System, path: Path) -> Path:
    """Write the block diagram of ``system`` to ``path`` (PNG or SVG); returns the path."""
    rows = {"controller": [b for b in system.blocks if b.side == "controller"]}
    rows["plant"] = [b for b in system.blocks if b.side == "plant"]
    width = max(len(r) for r in rows.values()) + 1
    fig, ax = subplots(figsize=(2.2 * width, 5.0))
    where: dict[str, tuple[float, float]] = {OUTSIDE: (-1.0, 0.5)}
    for y, (side, blocks) in zip((1.0, 0.0), rows.items(), strict=True):
        for x, block in enumerate(blocks):
            where[block.name] = (float(x), y)
            box = FancyBboxPatch(
                (x - 0.42, y - 0.2), 0.84, 0.4, boxstyle="round,pad=0.02", fc=COLOURS[side]
            )
            ax.add_patch(box)
            ax.text(x, y + 0.06, block.name, ha="center", va="center", fontsize=9, weight="bold")
            ax.text(x, y - 0.1, _rate(block.period_s), ha="center", va="center", fontsize=7)
    ax.add_patch(
        FancyBboxPatch((-1.4, 0.35), 0.8, 0.3, boxstyle="round,pad=0.02", fc=COLOURS[OUTSIDE])
    )
    ax.text(-1.0, 0.5, "outside\ninputs", ha="center", va="center", fontsize=8)
    pairs: dict[tuple[str, str], int] = defaultdict(int)
    for destination, source in system.connections.items():
        pairs[(Port.parse(source).block, Port.parse(destination).block)] += 1
    for (src, dst), count in pairs.items():
        (x0, y0), (x1, y1) = where[src], where[dst]
        bend = 0.25 if y0 == y1 else 0.1
        arrow = FancyArrowPatch(
            (x0, y0),
            (x1, y1),
            arrowstyle="-|>",
            mutation_scale=10,
            connectionstyle=f"arc3,rad={bend}",
            shrinkA=14,
            shrinkB=14,
            lw=0.6 + 0.3 * min(count, 4),
            color="#555555",
            alpha=0.8,
        )
        ax.add_patch(arrow)
    ax.text(-1.4, 1.3, "controller (runs on live signals)", fontsize=9, color="#2060a0")
    ax.text(-1.4, -0.38, "plant (simulated; the device when live)", fontsize=9, color="#a06020")
    ax.set_xlim(-1.6, width - 1 + 0.6)
    ax.set_ylim(-0.5, 1.45)
    ax.set_axis_off()
    ax.set_title(f"{system.name}: blocks in run order, arrows = signals (thicker: more)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return path
