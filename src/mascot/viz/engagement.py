"""The engagement chart of a run, like the left plot of the paper's Figure 4.

One row per agent (scenario order, top to bottom). A bar from confirmation to finish for
every request round an agent carries out: ``S_ij`` on the row of the server ``j`` of a
service of agent ``i``, ``F_ij`` on the row of the follower ``j`` of a formation of leader
``i``. The leader's own formation task (it must reach its formation task while ``j``
follows) is shown on the leader's row as a lighter, hatched bar. A round not finished by
the end of the run is drawn to the end with a dashed outline and a ``...`` label.
Bars are coloured by the requesting agent ``i`` (the colours of the snapshots), as the
legend says. A request that was sent but never confirmed (denied, or unanswered by the end)
is marked by a cross at its sending time on the row of the agent it was sent to; requests
that were never sent are listed under the chart.

Every bar label has one font size, that of the narrowest lane, and the legend of bar
styles lists only the styles drawn (no "unfinished" entry when every round finished).

Bars carry ``gid`` tags ``engagement:<request>:<round>:<role>`` with role ``server``,
``follower`` or ``leader``, their labels ``bar_label:<request>:<round>:<role>``; the crosses
``unconfirmed:<request>:<round>``; the list of requests never sent ``never_sent``.
"""

from __future__ import annotations

from pathlib import Path

from matplotlib.artist import Artist
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Rectangle

from ..epsilons import TIME_EPS
from ..run.record import RunRecord
from .common import agent_colors, new_figure, save_figure
from .intervals import Engagement, engagements

__all__ = ["engagement_chart", "engagement_label", "request_label"]


def engagement_label(e: Engagement, *, math: bool = True) -> str:
    """``S_ij`` / ``F_ij`` for an engagement (mathtext when ``math`` and ids allow it).

    Parameters
    ----------
    e
        The engagement.
    math
        Use mathtext subscripts when both ids are alphanumeric.
    """
    return request_label(e.kind, e.requester, e.server, math=math)


def request_label(kind: str, i: str, j: str, *, math: bool = True) -> str:
    """``S_ij`` (service) or ``F_ij`` (formation) of agent ``i`` to agent ``j``.

    Parameters
    ----------
    kind
        ``service`` or ``formation``.
    i, j
        The requester and the agent asked.
    math
        Use mathtext subscripts when both ids are alphanumeric.
    """
    letter = "S" if kind == "service" else "F"
    sub = f"{i}{j}" if len(i) == 1 and len(j) == 1 else f"{i},{j}"
    if math and (i + j).isalnum():
        return f"${letter}_{{{sub}}}$"
    return f"{letter}_{sub}"


def _lanes(bars: list[tuple[float, float]]) -> list[int]:
    """Greedy interval partitioning: a lane index per bar so that bars in a lane never overlap."""
    ends: list[float] = []
    lanes = [0] * len(bars)
    for k in sorted(range(len(bars)), key=lambda k: bars[k][0]):
        s, e = bars[k]
        for lane, end in enumerate(ends):
            if s >= end - TIME_EPS:
                ends[lane], lanes[k] = e, lane
                break
        else:
            ends.append(e)
            lanes[k] = len(ends) - 1
    return lanes


def _label_size(lanes: int) -> float:
    """Font size (points) of the bar labels: one size that fits the narrowest lane.

    A row is 0.75 row units tall and split into ``lanes`` lanes; 9 points fit a whole row,
    8 a half, and narrower lanes take a point less each, down to 6.
    """
    return 9.0 if lanes <= 1 else max(6.0, 10.0 - lanes)


def engagement_chart(run: RunRecord, path: str | Path | None = None, *, dpi: float = 150) -> Figure:
    """Which agent serves which request when (the left plot of the paper's Figure 4).

    Parameters
    ----------
    run
        A run read by :func:`mascot.run.read.load_run`. Intervals come from summary.json
        ``requests`` (events.jsonl when the summary lists none).
    path
        When given, the figure is written there (atomically; format from the extension).
    dpi
        Resolution of the written file.

    Returns
    -------
    Figure
        One axes; see the module docstring for the bars' ``gid``.
    """
    agents = run.agents
    colors = agent_colors(agents)
    row_of = {a: len(agents) - 1 - k for k, a in enumerate(agents)}
    per_row: dict[str, list[tuple[Engagement, str]]] = {a: [] for a in agents}
    engaged = engagements(run)
    for e in engaged:
        if e.server in per_row:
            per_row[e.server].append((e, "server" if e.kind == "service" else "follower"))
        if e.kind == "formation" and e.requester in per_row:
            per_row[e.requester].append((e, "leader"))

    wide = len(agents) > 12  # the colour legend takes two columns
    fig = new_figure((9.5 if wide else 8.0, 0.65 * len(agents) + 2.0), layout="constrained")
    ax = fig.add_subplot()
    lanes_of = {a: _lanes([(e.start, e.end) for e, _ in items]) for a, items in per_row.items()}
    most = max((max(ls, default=0) + 1 for ls in lanes_of.values()), default=1)
    label_size = _label_size(most)  # one size for every bar: the narrowest lane's
    drawn: set[str] = set()  # the kinds of bar drawn, so the legend lists only those
    for a, items in per_row.items():
        lanes = lanes_of[a]
        n = max(lanes, default=0) + 1
        height = 0.75 / n
        for (e, role), lane in zip(items, lanes, strict=True):
            y0 = row_of[a] - 0.375 + lane * height
            color = colors.get(e.requester, "0.5")
            leader = role == "leader"
            rect = Rectangle(
                (e.start, y0),
                e.end - e.start,
                height * 0.92,
                fc=color,
                alpha=0.3 if leader else (0.55 if not e.finished else 0.85),
                hatch="///" if leader else None,
                ec=color if leader else "k",
                lw=0.8,
                ls="--" if not e.finished else "-",
                gid=f"engagement:{e.name}:{e.round}:{role}",
            )
            ax.add_patch(rect)
            drawn.add("leader" if leader else "serving")
            if not e.finished:
                drawn.add("unfinished")
            label = engagement_label(e) + ("" if e.finished else " ...")
            ax.text(
                (e.start + e.end) / 2,
                y0 + height * 0.46,
                label,
                ha="center",
                va="center",
                fontsize=label_size,
                color="0.2" if leader else "k",
                gid=f"bar_label:{e.name}:{e.round}:{role}",
            )
    # requests that never led to a bar: sent and not confirmed, or never sent at all
    denied = {(ev.get("request"), ev.get("agent")) for ev in run.events_of("request_denied")}
    never_sent = []
    rounds: dict[str, int] = {}
    marks = 0
    for req in run.requests:
        name = str(req.get("name"))
        k = rounds[name] = rounds.get(name, -1) + 1
        if req.get("confirmed_at") is not None:
            continue
        i, j = str(req.get("from")), str(req.get("to"))
        label = request_label(str(req.get("kind")), i, j)
        if req.get("sent_at") is None:
            never_sent.append(label)
            continue
        if j not in row_of:
            continue
        t = float(req["sent_at"])
        why = "denied" if (name, j) in denied else "unanswered"
        ax.plot(
            [t],
            [row_of[j]],
            "x",
            color=colors.get(i, "0.5"),
            ms=9,
            mew=2,
            gid=f"unconfirmed:{name}:{k}",
            zorder=5,
        )
        ax.text(t, row_of[j] + 0.2, f"{label} {why}", ha="center", va="bottom", fontsize=7)
        marks += 1
    t_end = max(run.t_end, float(run.summary.horizon or 0.0))
    ax.set_xlim(min(0.0, run.t_start), t_end)
    ax.set_ylim(-0.6, len(agents) - 0.4)
    ax.set_yticks([row_of[a] for a in agents], [f"agent {a}" for a in agents])
    ax.set_xlabel("t (s)")
    ax.grid(axis="x", lw=0.4, alpha=0.6)
    ax.set_title(
        "Engagement: the row of agent j shows when it carries out request "
        "$S_{ij}$ / $F_{ij}$ of agent i\nbar colour = the requesting agent i",
        fontsize=10,
    )
    kinds: list[Artist] = [
        patch
        for kind, patch in (
            ("serving", Patch(fc="0.5", ec="k", alpha=0.85, label="serving / following")),
            (
                "leader",
                Patch(fc="0.5", ec="0.5", alpha=0.3, hatch="///", label="leader's formation task"),
            ),
            (
                "unfinished",
                Patch(fc="0.5", ec="k", alpha=0.55, ls="--", label="unfinished at end of run"),
            ),
        )
        if kind in drawn
    ]
    if marks:
        kinds.append(
            Line2D([], [], ls="", marker="x", color="0.3", ms=8, mew=2, label="sent, not confirmed")
        )
    note = "never sent: " + ", ".join(never_sent)
    if never_sent:  # a legend row of its own: the layout keeps it clear of everything
        kinds.append(Line2D([], [], ls="", label=note))
    if kinds:
        legend = fig.legend(
            handles=kinds,
            loc="outside lower center",
            ncols=min(len(kinds), 4),
            fontsize=8,
            frameon=False,
        )
        for text in legend.get_texts():
            if never_sent and text.get_text() == note:
                text.set_gid("never_sent")
    requesters = [a for a in agents if any(e.requester == a for e in engaged)]
    if requesters:
        fig.legend(
            handles=[
                Patch(fc=colors[a], ec="k", alpha=0.85, label=f"agent {a}") for a in requesters
            ],
            loc="outside right upper",
            ncols=2 if wide else 1,
            fontsize=8,
            title="bar colour:\nrequested by",
            title_fontsize=8,
            frameon=False,
        )
    if path is not None:
        save_figure(fig, path, dpi=dpi)
    return fig
