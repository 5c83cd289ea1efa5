"""Formation error against the performance function, like the right plot of Figure 4.

``mu_ij(t) = e_ij^T e_ij`` (Eq. (3)) and ``rho_ij(t)`` (Eq. (5)) on a log axis for one
formation request, from formation.csv; the confirmation-to-release interval of each round is
shaded (from summary.json, else the extent of the rows), the sample where ``mu / rho`` is
largest is marked, and samples logged with ``h = false`` are crossed in red.

Artists carry ``gid`` tags ``mu``, ``rho``, ``max_ratio``, ``h_false`` and ``interval:<k>``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from ..epsilons import TIME_EPS
from ..errors import RunDirError
from ..run.record import FORMATION_FILE, RunRecord
from .common import agent_colors, new_figure, save_figure

__all__ = ["formation_error"]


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
            float(r["finished_at"]) if r["finished_at"] is not None else run.t_end,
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
    for n, (a, b) in enumerate(rounds):
        ax.axvspan(
            a,
            b,
            color=color,
            alpha=0.12,
            lw=0,
            gid=f"interval:{n}",
            label=f"[{a:.1f} s, {b:.1f} s]" if n == 0 else None,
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
    low = np.nanmin(mu) if np.isfinite(mu).any() else np.nanmin(rho)
    ax.set_ylim(bottom=max(low, np.nanmin(rho) * 1e-6) / 2)  # not 30 empty decades
    ax.set_xlabel("t (s)")
    ax.set_ylabel(r"$\mu_{ij}$ and $\rho_{ij}$ (m$^2$)")
    ax.set_title(f"Formation {request}: leader {tr.leader}, follower {tr.follower}", fontsize=10)
    ax.grid(which="major", lw=0.4, alpha=0.6)
    ax.legend(fontsize=8, loc="best")
    if path is not None:
        save_figure(fig, path, dpi=dpi)
    return fig
