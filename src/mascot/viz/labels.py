"""Where text labels go on a workspace plot: clear of markers and of each other.

The snapshot panels (Figure 3) and the animation put an id next to every agent and a
proposition (``R0 ... R6``) next to every region. Each label has a few candidate places
around what it names, in order of preference; :func:`place` takes the first one whose box
is clear of every obstacle (markers, the labels placed before it, the list of active
requests) and inside the axes, or, when none is clear, the one that covers least of them.
Boxes are axis-aligned rectangles in display pixels ``(x0, y0, x1, y1)``. Nothing here
draws, and the same inputs always give the same places, so a figure is reproducible.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

__all__ = ["Box", "Candidate", "overlap", "place", "text_box", "around_point", "around_disk"]

_CLEAR = 1e-6  # pixels²: a place covering less than this is clear (rounding of the areas)

Box = tuple[float, float, float, float]
"""``(x0, y0, x1, y1)`` in display pixels, ``x0 <= x1`` and ``y0 <= y1``."""


@dataclass(frozen=True)
class Candidate:
    """One place for a label: an offset (points) from its anchor and the text alignment.

    Attributes
    ----------
    dx, dy
        Offset of the text's reference point from the anchor, in points.
    ha, va
        Horizontal (``left``, ``center``, ``right``) and vertical (``bottom``, ``center``,
        ``top``) alignment of the text at that point, as matplotlib takes them.
    """

    dx: float
    dy: float
    ha: Literal["left", "center", "right"]
    va: Literal["bottom", "center", "top"]


def overlap(a: Box, b: Box) -> float:
    """Area (pixels²) that boxes ``a`` and ``b`` share; 0 when they only touch.

    Parameters
    ----------
    a, b
        The boxes.
    """
    w = min(a[2], b[2]) - max(a[0], b[0])
    h = min(a[3], b[3]) - max(a[1], b[1])
    return w * h if w > 0 and h > 0 else 0.0


def text_box(
    anchor: tuple[float, float], c: Candidate, size: tuple[float, float], scale: float
) -> Box:
    """The box of a text of ``size`` (pixels) placed at candidate ``c`` of ``anchor``.

    Parameters
    ----------
    anchor
        The anchor in display pixels.
    c
        The candidate place.
    size
        Width and height of the text (pixels).
    scale
        Pixels per point (``dpi / 72``).
    """
    w, h = size
    x = anchor[0] + c.dx * scale
    y = anchor[1] + c.dy * scale
    x0 = x if c.ha == "left" else (x - w if c.ha == "right" else x - w / 2)
    y0 = y if c.va == "bottom" else (y - h if c.va == "top" else y - h / 2)
    return (x0, y0, x0 + w, y0 + h)


def around_point(gap: float) -> tuple[Candidate, ...]:
    """Places beside a marker: the four diagonals first (upper right, upper left, lower
    right, lower left), then right, left, above, below, and the same again 2.2 times as far
    out, for a crowded spot.

    Parameters
    ----------
    gap
        Points from the marker's centre to the nearest edge of the text.
    """
    out = []
    for g in (gap, 2.2 * gap):
        d = g * 0.75  # a diagonal corner as far out as the straight places
        out += [
            Candidate(d, d, "left", "bottom"),
            Candidate(-d, d, "right", "bottom"),
            Candidate(d, -d, "left", "top"),
            Candidate(-d, -d, "right", "top"),
            Candidate(g, 0, "left", "center"),
            Candidate(-g, 0, "right", "center"),
            Candidate(0, g, "center", "bottom"),
            Candidate(0, -g, "center", "top"),
        ]
    return tuple(out)


def around_disk(
    center: tuple[float, float], radius: float, gap: float
) -> list[tuple[tuple[float, float], Candidate]]:
    """Places for a region's name just outside its disk: above, below, right, left.

    Parameters
    ----------
    center
        The disk's centre (pixels).
    radius
        Its radius (pixels).
    gap
        Points between the disk's edge and the text.
    """
    x, y = center
    return [
        ((x, y + radius), Candidate(0, gap, "center", "bottom")),
        ((x, y - radius), Candidate(0, -gap, "center", "top")),
        ((x + radius, y), Candidate(gap, 0, "left", "center")),
        ((x - radius, y), Candidate(-gap, 0, "right", "center")),
    ]


def place(
    size: tuple[float, float],
    places: Sequence[tuple[tuple[float, float], Candidate]],
    obstacles: Sequence[Box],
    bounds: Box,
    scale: float,
) -> tuple[int, Box]:
    """The first clear place for a label, else the one that covers least.

    Parameters
    ----------
    size
        Width and height of the label's text (pixels).
    places
        ``(anchor, candidate)`` pairs in order of preference (anchors in pixels).
    obstacles
        Boxes the label must not cover (markers, labels already placed, ...).
    bounds
        The axes' box: a label should stay inside it.
    scale
        Pixels per point.

    Returns
    -------
    tuple
        The index of the chosen place and the label's box there.
    """
    obs = np.asarray(obstacles, dtype=float).reshape(-1, 4)
    best, best_cost, best_box = 0, float("inf"), (0.0, 0.0, 0.0, 0.0)
    for k, (anchor, c) in enumerate(places):
        box = text_box(anchor, c, size, scale)
        inside = overlap(box, bounds)
        cost = max(size[0] * size[1] - inside, 0.0) * 4.0  # outside: worse than a cover
        w = np.minimum(obs[:, 2], box[2]) - np.maximum(obs[:, 0], box[0])
        h = np.minimum(obs[:, 3], box[3]) - np.maximum(obs[:, 1], box[1])
        cost += float(np.sum(np.where((w > 0) & (h > 0), w * h, 0.0)))
        if cost <= _CLEAR:
            return k, box
        if cost < best_cost:
            best, best_cost, best_box = k, cost, box
    return best, best_box
