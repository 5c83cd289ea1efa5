"""Formation error against the performance function, like the right plot of Figure 4.

``mu_ij(t) = e_ij^T e_ij`` (Eq. (3)) and ``rho_ij(t)`` (Eq. (5)) on a log axis for one
formation request, from formation.csv, over the formation's own interval: from its first
confirmation to just past its last release. Each release is a dotted line, and the time
after it (no formation until the next round) is grey, so the data's end reads as "the
leader met its task", not as a stall; a formation released before ``rho`` came near
``rho_inf`` says so in its title. The axis stops :data:`FLOOR_BELOW_RHO_INF` below
``rho_inf`` and a note says when ``mu`` dips below that. The sample where ``mu / rho`` is
largest is marked, and samples logged with ``h = false`` are crossed in red.

Artists carry ``gid`` tags ``mu``, ``rho``, ``max_ratio``, ``h_false``, ``release:<k>`` (the
line), ``released:<k>`` (the grey after it) and ``floor`` (the note).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ..epsilons import TIME_EPS
from ..errors import RunDirError
from ..run.record import FORMATION_FILE, RunRecord
from .common import agent_colors, new_figure, save_figure

__all__ = ["formation_error", "rho_floor", "FLOOR_BELOW_RHO_INF"]

FLOOR_BELOW_RHO_INF = 1e-4
"""The log axis ends this factor below ``rho_inf`` (Eq. (5)): an error 1 % of the funnel's
final radius. Below it ``mu`` is numerical noise of a formation already held (dips to 1e-10
m² where the error crosses zero), and the plot says when it cuts such dips off."""


def rho_floor(run: RunRecord, request: str, rho: np.ndarray) -> float:
    """The lowest value the formation plot shows: :data:`FLOOR_BELOW_RHO_INF` ``* rho_inf``.

    ``rho_inf`` is the request's, from summary.json's scenario; without it, the smallest
    logged ``rho`` (``rho`` decreases towards ``rho_inf``, Eq. (5)).

    Parameters
    ----------
    run
        The run.
    request
        The formation request's name.
    rho
        Its logged ``rho_ij(t)``.
    """
    rho_inf = float(np.nanmin(rho)) if rho.size else 1.0
    for r in run.scenario.get("requests", []) or []:
        if isinstance(r, dict) and r.get("name") == request:
            try:
                value = float(r["rho_inf"])
            except (KeyError, TypeError, ValueError):
                break
            if value > 0:
                rho_inf = value
            break
    return FLOOR_BELOW_RHO_INF * rho_inf


def _clip_to_floor(ax: Axes, mu: np.ndarray, rho: np.ndarray, floor: float) -> None:
    """Bottom of the log axis: just below the data, but never below ``floor``; say so if cut."""
    finite = mu[np.isfinite(mu) & (mu > 0)]
    low = min(float(finite.min()) if finite.size else np.inf, float(np.nanmin(rho)))
    ax.set_ylim(bottom=max(low / 2, floor))
    if low < floor:
        ax.text(
            0.01,
            0.015,
            rf"axis cut at $10^{{{math.log10(FLOOR_BELOW_RHO_INF):.0f}}}\,\rho_\infty$ = "
            f"{floor:.0e} m²: $\\mu$ dips below it",
            transform=ax.transAxes,
            ha="left",
            va="bottom",
            fontsize=7,
            color="0.3",
            gid="floor",
        )


def _with_gaps(t: np.ndarray, *ys: np.ndarray, dt: float) -> tuple[np.ndarray, ...]:
    """Insert NaN between rounds so that no line joins two separate rounds."""
    if t.size < 2:
        return (t, *ys)
    step = dt if dt > 0 else float(np.median(np.diff(t)))
    cut = np.nonzero(np.diff(t) > 1.5 * step + TIME_EPS)[0] + 1
    if not cut.size:
        return (t, *ys)
    ins = lambda a: np.insert(a.astype(float), cut, np.nan)  # noqa: E731
    return (ins(t), *(ins(y) for y in ys))


def formation_error(
    run: RunRecord, request: str, path: str | Path | None = None, *, dpi: float = 150
) -> Figure:
    """``mu(t)`` and ``rho(t)`` of one formation request (the right plot of Figure 4).

    Parameters
    ----------
    run
        A run read by :func:`mascot.run.read.load_run`.
    request
        The formation request's name (a key of ``run.formations``).
    path
        When given, the figure is written there (atomically; format from the extension).
    dpi
        Resolution of the written file.

    Returns
    -------
    Figure
        One axes with a log y axis; see the module docstring for the artists' ``gid``.

    Raises
    ------
    RunDirError
        formation.csv has no rows for ``request``.
    """
    tr = run.formations.get(request)
    if tr is None or len(tr) == 0:
        have = ", ".join(run.formations) or "none"
        raise RunDirError(
            f"{run.run_dir / FORMATION_FILE}: no rows for request {request!r} "
            f"(requests with rows: {have})"
        )
    ratio = tr.mu / tr.rho
    k = int(np.argmax(ratio))
    mu_plot = np.where(tr.mu > 0, tr.mu, np.nan)
    t, mu, rho = _with_gaps(tr.t, mu_plot, tr.rho, dt=run.dt)

    fig = new_figure((6.0, 3.8), layout="constrained")
    ax = fig.add_subplot()
    color = agent_colors(run.agents).get(tr.follower, "C0")
    ax.semilogy(t, rho, "-", color="k", lw=1.4, gid="rho", label=r"$\rho_{ij}(t)$")
    ax.semilogy(t, mu, "-", color=color, lw=1.4, gid="mu", label=r"$\mu_{ij}(t)$")
    rounds = [
        (
            float(r["confirmed_at"]),
            float(r["finished_at"]) if r["finished_at"] is not None else None,
        )
        for r in run.requests
        if r["name"] == request and r["confirmed_at"] is not None
    ]
    if not rounds:  # no summary entry: the extent of each run of consecutive rows
        rounds = [
            (float(np.nanmin(p)), float(np.nanmax(p)))
            for p in np.split(t, np.nonzero(np.isnan(t))[0])
            if np.isfinite(p).any()
        ]
    left = min([a for a, _ in rounds] + [float(tr.t[0])])
    right = max([b for _, b in rounds if b is not None] + [float(tr.t[-1])])
    margin = 0.04 * (right - left) if right > left else 0.1
    starts = sorted(a for a, _ in rounds)
    released = [b for _, b in rounds if b is not None]
    for n, b in enumerate(released):
        # the data end here because the leader met its formation task, not because mu
        # stalled: the line and the grey after it (no formation until the next round) say so
        until = min([a for a in starts if a > b + TIME_EPS] + [right + margin])
        ax.axvline(b, color="0.35", ls=":", lw=1.2, gid=f"release:{n}")
        ax.axvspan(
            b,
            until,
            color="0.6",
            alpha=0.18,
            lw=0,
            gid=f"released:{n}",
            label=f"released at {b:.2f} s: the leader met its task" if n == 0 else None,
        )
    if tr.mu[k] > 0:
        ax.plot(
            [tr.t[k]],
            [tr.mu[k]],
            "v",
            color="k",
            ms=7,
            gid="max_ratio",
            label=rf"max $\mu/\rho$ = {ratio[k]:.3g} at {tr.t[k]:.2f} s",
        )
    bad = ~tr.h
    if bad.any():
        ax.plot(
            tr.t[bad],
            np.where(tr.mu[bad] > 0, tr.mu[bad], np.nan),
            "x",
            color="red",
            ms=5,
            gid="h_false",
            label=r"$h_{ij}$ false",
        )
    # the formation's own interval, from its confirmation to just past its release
    ax.set_xlim(left, right + (margin if released else 0.0))
    floor = rho_floor(run, request, tr.rho)
    _clip_to_floor(ax, tr.mu, tr.rho, floor)
    ax.set_xlabel("t (s)")
    ax.set_ylabel(r"$\mu_{ij}$ and $\rho_{ij}$ (m$^2$)")
    title = f"Formation {request}: leader {tr.leader}, follower {tr.follower}"
    rho_inf = floor / FLOOR_BELOW_RHO_INF
    if released and float(np.nanmin(tr.rho)) > 10 * rho_inf:  # a short formation
        title += (
            f"\nheld {right - left:.2f} s, released before $\\rho$ reached "
            f"$\\rho_\\infty$ = {rho_inf:.0e} m²"
        )
    ax.set_title(title, fontsize=10)
    ax.grid(which="major", lw=0.4, alpha=0.6)
    ax.legend(fontsize=8, loc="best")
    if path is not None:
        save_figure(fig, path, dpi=dpi)
    return fig
