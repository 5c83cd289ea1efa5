"""Figures of a run (Figures 3 and 4 of the paper, and the animation), from the files only."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import imageio_ffmpeg
import numpy as np
import pytest
from matplotlib.transforms import Bbox
from PIL import Image

import mascot
from mascot.errors import RunDirError, ScenarioError
from mascot.run import load_run
from mascot.viz import (
    Engagement,
    Scene,
    agent_colors,
    animate,
    animation,
    engagement_chart,
    engagement_label,
    engagements,
    ffmpeg_exe,
    formation_error,
    frame_times,
    parse_snapshot_times,
    render_all,
    snapshot_panels,
    snapshot_times,
)

from .synthetic_run import build_synthetic_run


@pytest.fixture(scope="module")
def run(tmp_path_factory, case_study):
    d = tmp_path_factory.mktemp("run")
    build_synthetic_run(d, case_study.resolved())
    return load_run(d)


def _by_gid(ax, prefix):
    arts = [*ax.lines, *ax.patches]
    return {a.get_gid(): a for a in arts if (a.get_gid() or "").startswith(prefix)}


# ----------------------------------------------------------------------- snapshots


def test_snapshot_panel_draws_only_samples_up_to_its_time(run):
    fig = snapshot_panels(run)
    axes = [ax for ax in fig.axes if ax.get_visible()]
    assert [ax.get_title() for ax in axes] == ["t = 4.2 s", "t = 10.5 s", "t = 17 s", "t = 20 s"]
    for ax, t in zip(axes, (4.2, 10.5, 17.0, 20.0), strict=True):
        trails = _by_gid(ax, "trajectory:")
        assert set(trails) == {f"trajectory:{a}" for a in run.agents}
        for a, tr in run.trajectories.items():
            keep = tr.t <= t
            line = trails[f"trajectory:{a}"]
            np.testing.assert_array_equal(line.get_xdata(), tr.x[keep])
            np.testing.assert_array_equal(line.get_ydata(), tr.y[keep])
            marker = _by_gid(ax, f"agent:{a}")[f"agent:{a}"]
            assert (marker.get_xdata()[0], marker.get_ydata()[0]) == tr.position_at(t)
            assert any(txt.get_text() == a for txt in ax.texts)
        regions = _by_gid(ax, "region:")
        assert len(regions) == 7 and "workspace" in _by_gid(ax, "workspace")
    first = _by_gid(axes[0], "trajectory:")["trajectory:1"]
    assert 0 < len(first.get_xdata()) == 85 < len(run.trajectories["1"])


def test_snapshot_draws_the_formations_active_at_its_time(run):
    fig = snapshot_panels(run, times=(4.2, 8.0, 10.5))
    links = [_by_gid(ax, "formation:") for ax in fig.axes[:3]]
    assert {g for g, line in links[0].items() if line.get_visible()} == {"formation:F43:0"}
    line = links[0]["formation:F43:0"]
    p4, p3 = run.trajectories["4"].position_at(4.2), run.trajectories["3"].position_at(4.2)
    assert list(zip(line.get_xdata(), line.get_ydata(), strict=True)) == [p4, p3]
    assert {g for g, line in links[1].items() if line.get_visible()} == {"formation:F24:0"}
    assert not any(line.get_visible() for line in links[2].values())
    assert len(fig.axes) == 3  # one row of three


def test_snapshot_times_beyond_the_end_clamp_to_it(run):
    fig = snapshot_panels(run, times=(25.0,))
    ax = fig.axes[0]
    assert ax.get_title() == "t = 20 s"
    line = _by_gid(ax, "trajectory:")["trajectory:2"]
    assert len(line.get_xdata()) == len(run.trajectories["2"])


def test_snapshot_without_a_workspace_in_the_summary(run):
    bare = dataclasses.replace(run, summary=run.summary.replace(scenario={}))
    ax = snapshot_panels(bare, times=(3.0,)).axes[0]
    assert not _by_gid(ax, "region:")
    lo, hi = ax.get_xlim()
    assert lo <= min(tr.x.min() for tr in run.trajectories.values())
    assert hi >= max(tr.x.max() for tr in run.trajectories.values())


def test_default_snapshot_times(run):
    assert snapshot_times(run) == (4.2, 10.5, 17.0, 20.0)  # the case study: the paper's
    other = dataclasses.replace(
        run, summary=run.summary.replace(scenario={**run.scenario, "name": "g6"})
    )
    assert snapshot_times(other) == (5.0, 10.0, 15.0, 20.0)
    assert snapshot_times(other, 3) == (6.7, 13.3, 20.0)
    longer = dataclasses.replace(run, summary=run.summary.replace(horizon=45.0))
    assert snapshot_times(longer)[-1] == run.t_end  # the case study run for longer
    titles = [ax.get_title() for ax in snapshot_panels(other).axes if ax.get_visible()]
    assert titles == ["t = 5 s", "t = 10 s", "t = 15 s", "t = 20 s"]


def test_parse_snapshot_times():
    assert parse_snapshot_times("5,10,30") == (5.0, 10.0, 30.0)
    assert parse_snapshot_times(" 4.2, 0 ") == (4.2, 0.0)
    for text, reason in [
        ("", "give times in seconds"),
        ("5,x", "'x' is not a time in seconds"),
        ("5,-1", "'-1': times must be finite and >= 0"),
        ("nan", "'nan': times must be finite"),
        (",".join(["1"] * 13), "13 times given, at most 12 panels"),
    ]:
        with pytest.raises(ScenarioError, match=rf"^--snapshots: {re.escape(reason)}"):
            parse_snapshot_times(text)


def test_cli_snapshots_option(run, tmp_path):
    import shutil
    import subprocess
    import sys

    d = tmp_path / "run"
    shutil.copytree(run.run_dir, d, ignore=shutil.ignore_patterns("figures"))
    base = [sys.executable, "-m", "mascot.cli", "figures", str(d), "--no-animation"]
    ok = subprocess.run([*base, "--snapshots", "2,4,6"], capture_output=True, text=True)
    assert ok.returncode == 0, ok.stderr
    with Image.open(d / "figures" / "snapshots.png") as im:
        w, h = im.size
    assert w > 2 * h  # one row of three panels
    bad = subprocess.run([*base, "--snapshots", "2,soon"], capture_output=True, text=True)
    assert bad.returncode == 2
    assert bad.stderr.strip() == (
        "mascot: error: --snapshots: 'soon' is not a time in seconds (e.g. --snapshots 5,10,30)"
    )


def test_snapshot_legend_units_and_faded_trails(run):
    fig = snapshot_panels(run)
    texts = {t.get_text() for lg in fig.legends for t in lg.get_texts()}
    assert {f"agent {a}" for a in run.agents} <= texts
    assert {"start", "navigating (nav)", "in formation (form)"} <= texts
    assert {"formation: leader - follower", "trail: last 5 s", "earlier trail"} <= texts
    ax = fig.axes[2]  # t = 17 s
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("x (m)", "y (m)")
    tr = run.trajectories["1"]
    recent = _by_gid(ax, "trail:")["trail:1"]
    whole = _by_gid(ax, "trajectory:")["trajectory:1"]
    keep = (tr.t <= 17.0) & (tr.t >= 12.0 - 1e-9)
    np.testing.assert_array_equal(recent.get_xdata(), tr.x[keep])
    assert whole.get_alpha() < 0.5 and recent.get_alpha() in (None, 1.0)


def test_agent_labels_clear_of_every_marker(run):
    fig = snapshot_panels(run, times=(0.1, 4.2, 8.0, 12.0, 17.0, 20.0))
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    for ax in fig.axes[:6]:
        centres = [
            ax.transData.transform((m.get_xdata()[0], m.get_ydata()[0]))
            for m in _by_gid(ax, "agent:").values()
        ]
        labels = [t for t in ax.texts if (t.get_gid() or "").startswith("label:")]
        assert len(labels) == len(run.agents)
        for label in labels:
            box = label.get_window_extent(renderer)
            for c in centres:
                assert not box.contains(*c), (ax.get_title(), label.get_text())


def _label_boxes(ax, renderer):
    """Text boxes of the agent ids and region names, and the agents' marker boxes (pixels)."""
    texts = {
        t.get_gid(): t.get_window_extent(renderer)
        for t in ax.texts
        if (t.get_gid() or "").startswith(("label:", "region_label:"))
    }
    half = 3.8 * ax.figure.dpi / 72  # a 7-point marker and its edge
    markers = {}
    for gid, m in _by_gid(ax, "agent:").items():
        x, y = ax.transData.transform((m.get_xdata()[0], m.get_ydata()[0]))
        markers[gid] = Bbox.from_extents(x - half, y - half, x + half, y + half)
    return texts, markers


def _assert_clear(ax, renderer, where):
    texts, markers = _label_boxes(ax, renderer)
    assert len(texts) == len(_by_gid(ax, "agent:")) + len(_by_gid(ax, "region:"))
    names = sorted(texts)
    for k, a in enumerate(names):
        for b in names[k + 1 :]:
            assert not texts[a].overlaps(texts[b]), (where, a, b)
        for m, box in markers.items():
            assert not texts[a].overlaps(box), (where, a, m)
        assert ax.bbox.contains(*texts[a].min) and ax.bbox.contains(*texts[a].max), (where, a)
    for link in _by_gid(ax, "formation:").values():  # no label on a formation's dashed line
        if link.get_visible():
            (x0, y0), (x1, y1) = ax.transData.transform(
                np.column_stack((link.get_xdata(), link.get_ydata()))
            )
            for u in np.linspace(0, 1, 50):
                p = (x0 + u * (x1 - x0), y0 + u * (y1 - y0))
                assert not any(b.contains(*p) for b in texts.values()), (where, link.get_gid())


def test_labels_never_cover_a_marker_or_each_other(run):
    # the paper's times, laid out as the file is
    fig = snapshot_panels(run)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    for ax in fig.axes[:4]:
        _assert_clear(ax, renderer, ax.get_title())
    # and every half second of the run, on one panel whose region names move too
    from mascot.viz.common import new_figure

    fig = new_figure((4.5, 4.5))
    scene = Scene(fig.add_subplot(), run, place_regions=True)
    renderer = fig.canvas.get_renderer()
    for t in np.arange(0.0, 20.01, 0.5):
        scene.update(float(t))
        fig.canvas.draw()
        _assert_clear(scene.ax, renderer, f"t = {t}")


def test_case_study_labels_clear_at_the_papers_times(case_study_run):
    # at 10.5 s agent 1 stands just left of R2's name: the name moves below its disk
    fig = snapshot_panels(load_run(case_study_run))
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    for ax in fig.axes[:4]:
        _assert_clear(ax, renderer, ax.get_title())


def test_label_places_are_deterministic(run):
    def places(fig):
        return [
            (t.get_gid(), t.xy, t.get_position(), t.get_ha(), t.get_va())
            for ax in fig.axes
            for t in ax.texts
            if (t.get_gid() or "").startswith(("label:", "region_label:"))
        ]

    assert places(snapshot_panels(run, times=(10.5, 17.0))) == places(
        snapshot_panels(run, times=(10.5, 17.0))
    )


def test_snapshots_list_the_active_requests(run):
    fig = snapshot_panels(run, times=(4.2, 12.0))
    active = [next(t for t in ax.texts if t.get_gid() == "active") for ax in fig.axes[:2]]
    assert active[0].get_text() == "active: F\u2084\u2083 S\u2081\u2082 S\u2083\u2081"
    assert active[1].get_text() == "active: S\u2081\u2083"  # unfinished at the end


def _lab(color):
    from matplotlib.colors import to_rgb

    c = np.array(to_rgb(color))
    c = np.where(c > 0.04045, ((c + 0.055) / 1.055) ** 2.4, c / 12.92)
    m = np.array([[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722], [0.0193, 0.1192, 0.9505]])
    xyz = m @ c / np.array([0.95047, 1.0, 1.08883])
    f = np.where(xyz > 0.008856, np.cbrt(xyz), 7.787 * xyz + 16 / 116)
    return np.array([116 * f[1] - 16, 500 * (f[0] - f[1]), 200 * (f[1] - f[2])])


def test_agent_colours_stay_distinct_beyond_ten_agents():
    four = agent_colors(["1", "2", "3", "4"])
    assert list(four.values()) == ["#1f77b4", "#d62728", "#2ca02c", "#ff7f0e"]  # unchanged
    ids = [str(k) for k in range(1, 17)]
    c16 = agent_colors(ids)
    assert len(set(c16.values())) == 16 and c16["1"] != c16["10"]
    labs = [_lab(c) for c in agent_colors([str(k) for k in range(18)]).values()]
    closest = min(np.linalg.norm(a - b) for k, a in enumerate(labs) for b in labs[k + 1 :])
    assert closest > 25  # CIE76: clearly different colours
    assert len(set(agent_colors([str(k) for k in range(40)]).values())) == 40


# ---------------------------------------------------------------------- engagement


def test_engagement_chart_rows_bars_and_labels(run):
    ax = engagement_chart(run).axes[0]
    bars = _by_gid(ax, "engagement:")
    assert set(bars) == {
        "engagement:F43:0:follower",
        "engagement:F43:0:leader",
        "engagement:S12:0:server",
        "engagement:S31:0:server",
        "engagement:S13:0:server",
        "engagement:F24:0:follower",
        "engagement:F24:0:leader",
    }  # F31 was denied: no bar
    row = {a: 3 - k for k, a in enumerate(run.agents)}  # agent 1 on top

    def span(gid):
        r = bars[gid]
        return r.get_x(), r.get_x() + r.get_width(), r.get_y() + r.get_height() / 2

    assert span("engagement:S12:0:server") == pytest.approx((0.6, 4.2, row["2"]), abs=0.05)
    assert span("engagement:S31:0:server") == pytest.approx((0.6, 7.1, row["1"]), abs=0.05)
    assert span("engagement:F43:0:follower") == pytest.approx((0.1, 5.5, row["3"]), abs=0.05)
    assert span("engagement:F43:0:leader") == pytest.approx((0.1, 5.5, row["4"]), abs=0.05)
    assert span("engagement:S13:0:server") == pytest.approx((5.5, 20.0, row["3"]), abs=0.05)
    assert bars["engagement:S13:0:server"].get_linestyle() == "--"  # unfinished
    assert bars["engagement:S12:0:server"].get_linestyle() == "-"
    assert bars["engagement:F24:0:leader"].get_hatch() == "///"  # the leader's own task
    assert bars["engagement:F24:0:follower"].get_hatch() is None
    assert (
        bars["engagement:F24:0:leader"].get_alpha() < bars["engagement:F24:0:follower"].get_alpha()
    )
    texts = {t.get_text() for t in ax.texts}
    assert {"$S_{12}$", "$S_{31}$", "$F_{43}$", "$F_{24}$", "$S_{13}$ ..."} <= texts
    assert [t.get_text() for t in ax.get_yticklabels()] == [f"agent {a}" for a in run.agents]


def test_engagement_chart_explains_colour_and_marks_requests_without_a_bar(run):
    fig = engagement_chart(run)
    ax = fig.axes[0]
    assert "colour" in ax.get_title() and "requesting agent" in ax.get_title()
    (who,) = [lg for lg in fig.legends if lg.get_title().get_text()]
    assert who.get_title().get_text() == "bar colour:\nrequested by"
    requesters = {e.requester for e in engagements(run)}
    assert [t.get_text() for t in who.get_texts()] == [
        f"agent {a}" for a in run.agents if a in requesters
    ]
    # F31 was sent at 14.8 s and denied by agent 1: a cross on agent 1's row
    cross = next(line for line in ax.lines if line.get_gid() == "unconfirmed:F31:0")
    row = {a: 3 - k for k, a in enumerate(run.agents)}
    assert (cross.get_xdata()[0], cross.get_ydata()[0]) == pytest.approx((14.8, row["1"]))
    assert any(t.get_text() == "$F_{31}$ denied" for t in ax.texts)
    never = {**run.requests[0], "name": "S42", "from": "4", "to": "2", "kind": "service"}
    never.update(sent_at=None, confirmed_at=None, finished_at=None)
    more = dataclasses.replace(run, summary=run.summary.replace(requests=[*run.requests, never]))
    texts = engagement_chart(more).findobj(lambda a: a.get_gid() == "never_sent")
    (note,) = texts
    assert note.get_text() == "never sent: $S_{42}$"


def _legend_of_styles(fig):
    (styles,) = [lg for lg in fig.legends if not lg.get_title().get_text()]
    return [t.get_text() for t in styles.get_texts()]


def test_engagement_legend_lists_only_the_styles_drawn(run):
    fig = engagement_chart(run)
    assert _legend_of_styles(fig) == [
        "serving / following",
        "leader's formation task",
        "unfinished at end of run",  # S13 is unfinished
        "sent, not confirmed",  # F31 was denied
    ]
    done = [
        {**r, "finished_at": r["finished_at"] if r["finished_at"] is not None else 19.0}
        for r in run.requests
        if r["confirmed_at"] is not None
    ]
    finished = dataclasses.replace(run, summary=run.summary.replace(requests=done))
    assert _legend_of_styles(engagement_chart(finished)) == [
        "serving / following",
        "leader's formation task",
    ]


def test_engagement_bar_labels_have_one_size(run):
    extra = {
        "name": "S42",
        "from": "4",
        "to": "2",
        "kind": "service",
        "task": "F R4",
        "sent_at": 1.0,
        "confirmed_at": 1.0,
        "finished_at": 3.0,
    }  # overlaps S12 on agent 2's row: two lanes there, one elsewhere
    more = dataclasses.replace(run, summary=run.summary.replace(requests=[*run.requests, extra]))
    ax = engagement_chart(more).axes[0]
    labels = [t for t in ax.texts if (t.get_gid() or "").startswith("bar_label:")]
    assert len(labels) == len(_by_gid(ax, "engagement:"))
    assert len({t.get_fontsize() for t in labels}) == 1


def test_overlapping_rounds_on_one_row_get_separate_lanes(run):
    extra = {
        "name": "S42",
        "from": "4",
        "to": "2",
        "kind": "service",
        "task": "F R4",
        "sent_at": 1.0,
        "confirmed_at": 1.0,
        "finished_at": 3.0,
    }
    more = dataclasses.replace(run, summary=run.summary.replace(requests=[*run.requests, extra]))
    bars = _by_gid(engagement_chart(more).axes[0], "engagement:")
    a, b = bars["engagement:S12:0:server"], bars["engagement:S42:0:server"]
    assert a.get_y() + a.get_height() <= b.get_y() or b.get_y() + b.get_height() <= a.get_y()


def test_engagements_from_events_match_the_summary(run):
    from_summary = engagements(run)
    no_requests = dataclasses.replace(run, summary=run.summary.replace(requests=[]))
    from_events = engagements(no_requests)
    key = lambda e: (e.name, e.kind, e.requester, e.server, e.finished)  # noqa: E731
    assert sorted(map(key, from_events)) == sorted(map(key, from_summary))
    for e, f in zip(sorted(from_events, key=key), sorted(from_summary, key=key), strict=True):
        assert (e.start, e.end) == pytest.approx((f.start, f.end))
    assert {e.name for e in from_summary} == {"F43", "S12", "S31", "S13", "F24"}


def test_engagement_label():
    e = Engagement("X", "service", "10", "2", 0.0, 1.0, True)
    assert engagement_label(e) == "$S_{10,2}$"
    assert engagement_label(dataclasses.replace(e, kind="formation", requester="1")) == "$F_{12}$"
    assert engagement_label(dataclasses.replace(e, requester="a_b"), math=True) == "S_a_b,2"


# ----------------------------------------------------------------------- formation


def test_formation_error_plots_mu_and_rho_on_a_log_axis(run):
    ax = formation_error(run, "F24").axes[0]
    tr = run.formations["F24"]
    assert ax.get_yscale() == "log"
    assert ax.get_ylabel().endswith("(m$^2$)") and ax.get_xlabel() == "t (s)"
    lines = _by_gid(ax, "")
    np.testing.assert_array_equal(lines["rho"].get_ydata(), tr.rho)
    np.testing.assert_array_equal(lines["mu"].get_xdata(), tr.t)
    k = int(np.argmax(tr.mu / tr.rho))
    assert (lines["max_ratio"].get_xdata()[0], lines["max_ratio"].get_ydata()[0]) == (
        tr.t[k],
        tr.mu[k],
    )
    assert "h_false" not in lines
    assert "F24" in ax.get_title() and "leader 2" in ax.get_title()


def test_formation_plot_spans_its_own_interval_and_marks_the_release(run):
    ax = formation_error(run, "F24").axes[0]
    arts = _by_gid(ax, "")
    # no shading over the whole axis: only the time after the release is grey
    assert not any(g.startswith("interval:") for g in arts)
    release = arts["release:0"]
    assert release.get_xdata()[0] == pytest.approx(9.4)
    x0, x1 = ax.get_xlim()
    assert x0 == pytest.approx(7.7) and 9.4 < x1 < 9.4 + 0.1 * (9.4 - 7.7)
    grey = arts["released:0"]
    assert grey.get_x() == pytest.approx(9.4)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "released at 9.40 s: the leader met its task" in labels
    assert not any(p.get_gid() == "released:0" and p.get_x() < 9.4 for p in ax.patches)


def test_formation_plot_axis_stops_below_rho_inf_and_says_so(run):
    tr = run.formations["F43"]
    mu = tr.mu.copy()
    mu[40] = 1e-12  # a zero crossing of the error
    dipped = dataclasses.replace(run, formations={"F43": dataclasses.replace(tr, mu=mu)})
    ax = formation_error(dipped, "F43").axes[0]
    rho_inf = next(r["rho_inf"] for r in run.scenario["requests"] if r["name"] == "F43")
    assert ax.get_ylim()[0] == pytest.approx(1e-4 * rho_inf)
    (note,) = [t for t in ax.texts if t.get_gid() == "floor"]
    assert "dips below it" in note.get_text() and "1e-08 m²" in note.get_text()
    clean = formation_error(run, "F24").axes[0]  # mu far above the floor: no cut, no note
    assert clean.get_ylim()[0] > 1e-4 * rho_inf
    assert not [t for t in clean.texts if t.get_gid() == "floor"]


def test_a_short_formation_says_it_was_released_early(run):
    title = formation_error(run, "F24").axes[0].get_title()
    assert "released before" in title and "held 1.70 s" in title
    assert "released before" not in formation_error(run, "F43").axes[0].get_title()


def test_formation_error_marks_samples_with_h_false(run):
    tr = run.formations["F43"]
    h = tr.h.copy()
    h[5:8] = False
    bad = dataclasses.replace(run, formations={"F43": dataclasses.replace(tr, h=h)})
    marks = _by_gid(formation_error(bad, "F43").axes[0], "h_false")["h_false"]
    np.testing.assert_array_equal(marks.get_xdata(), tr.t[5:8])


def test_formation_error_of_an_unknown_request(run):
    with pytest.raises(
        RunDirError,
        match=r"formation.csv: no rows for request 'F99' "
        r"\(requests with rows: F43, F24\)$",
    ):
        formation_error(run, "F99")


# ---------------------------------------------------------------- files, animation


def test_render_all_writes_valid_files_atomically(run, tmp_path):
    paths = render_all(run, tmp_path, max_frames=12, progress=False, dpi=80)
    fig_dir = tmp_path / "figures"
    assert [p.name for p in paths] == [
        "snapshots.png",
        "engagement.png",
        "formation_F43.png",
        "formation_F24.png",
        "animation.gif",
        "animation.mp4",
    ]
    assert sorted(p.name for p in fig_dir.iterdir()) == sorted(p.name for p in paths)
    for p in paths[:-2]:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert 5_000 < p.stat().st_size < 2_000_000
        with Image.open(p) as im:
            assert im.format == "PNG" and min(im.size) > 250
    gif, mp4 = paths[-2:]
    assert gif.read_bytes()[:6] == b"GIF89a" and 5_000 < gif.stat().st_size < 5_000_000
    with Image.open(gif) as im:
        assert im.n_frames == 12 and im.size == (640, 720)
    assert mp4.read_bytes()[4:8] == b"ftyp"
    frames, _ = imageio_ffmpeg.count_frames_and_secs(str(mp4))  # decoded by ffmpeg
    assert frames == 12


def test_animate_frames_and_missing_ffmpeg(run, tmp_path, monkeypatch, caplog):
    times = frame_times(run)
    assert times[0] == run.t_start and times[-1] == run.t_end and len(times) == 101
    assert len(frame_times(run, fps=50, speed=0.5)) == 200  # capped by max_frames
    with pytest.raises(ValueError, match="`fps` > 0"):
        frame_times(run, fps=0)
    monkeypatch.setattr(
        "mascot.viz.animation.ffmpeg_exe", lambda: (None, "imageio-ffmpeg found no ffmpeg")
    )
    with caplog.at_level("WARNING", logger="mascot.viz.animation"):
        out = animate(
            run, tmp_path / "a.gif", tmp_path / "a.mp4", fps=5, max_frames=3, progress=False
        )
    assert out == [tmp_path / "a.gif"] and not (tmp_path / "a.mp4").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.gif"]
    (rec,) = [r for r in caplog.records if r.levelname == "WARNING"]
    assert rec.getMessage() == f"{tmp_path / 'a.mp4'} not written: imageio-ffmpeg found no ffmpeg"


def test_ffmpeg_comes_with_the_package():
    exe, note = ffmpeg_exe()
    assert exe is not None and Path(exe).exists(), note


def test_animation_has_a_legend_and_readable_fonts(run):
    fig, scene = animation._figure(run, 100, 10)
    texts = [t.get_text() for lg in fig.legends for t in lg.get_texts()]
    assert {f"agent {a}" for a in run.agents} <= set(texts)
    assert {"start", "navigating (nav)", "in formation (form)"} <= set(texts)
    assert min(t.get_fontsize() for lg in fig.legends for t in lg.get_texts()) >= 9
    w, h = fig.get_size_inches() * fig.dpi
    assert round(w) % 16 == 0 and round(h) % 16 == 0  # H.264 macro blocks, no rescale
    scene.update(8.0)
    assert scene.title.get_text() == "t = 8.0 s"
    assert scene.active.get_text() == "active: S\u2081\u2083 F\u2082\u2084"


def test_matplotlib_stays_inside_viz_and_pyplot_is_never_used():
    src = Path(mascot.__file__).parent
    for path in src.rglob("*.py"):
        text = path.read_text()
        assert not re.search(r"^\s*(import|from) matplotlib\.pyplot", text, re.M), path
        if path.parent.name != "viz":
            assert not re.search(r"^\s*(import|from) matplotlib", text, re.M), path


def test_public_names_are_documented():
    import mascot.viz as viz

    for name in viz.__all__:
        obj = getattr(viz, name)
        if callable(obj):
            assert obj.__doc__ and obj.__doc__.strip(), name


def test_figure_format_follows_the_extension(run, tmp_path):
    formation_error(run, "F43", tmp_path / "f.svg")
    engagement_chart(run, tmp_path / "e.pdf")
    assert (tmp_path / "f.svg").read_text().lstrip().startswith("<?xml")
    assert (tmp_path / "e.pdf").read_bytes()[:5] == b"%PDF-"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["e.pdf", "f.svg"]
