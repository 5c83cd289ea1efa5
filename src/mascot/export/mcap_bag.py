"""A run directory as a ROS 2 bag in MCAP, with standard message types (docs/export.md).

Topics (``<agent>`` and ``<request>`` made valid ROS names, e.g. agent ``1`` ->
``agent_1``):

- ``/<agent>/pose``: ``geometry_msgs/msg/PoseStamped``, one per row of trajectory.csv;
- ``/<agent>/plan``: ``nav_msgs/msg/Path``, one per ``plan_initial`` / ``plan_changed`` event;
- ``/regions``: ``visualization_msgs/msg/MarkerArray``, once, at the start of the run;
- ``/formation/<request>/mu``, ``.../rho``: ``std_msgs/msg/Float64``, and ``.../h``:
  ``std_msgs/msg/Bool``, one per row of formation.csv (Eqs. (3), (5), (6));
- ``/events``: ``std_msgs/msg/String``, one per line of events.jsonl.

Every message is stamped (log time, publish time and ``header.stamp``) with the simulated
time of its row: ``t`` seconds after the epoch, so a run starts at 1970-01-01 00:00:00.
Poses are in the frame ``map`` (the workspace frame, metres); the orientation is the
heading ``theta`` (a rotation about z) where trajectory.csv has a ``theta`` column, and the
identity where it has none (the paper's agents are points, Section III-A). The plan is the
path through the centres of the regions still to visit (prefix, then one round of the
suffix). ``/events`` carries each line of events.jsonl unchanged.

The bag is written to ``NAME.mcap.tmp`` and renamed when complete.
"""

from __future__ import annotations

import heapq
import json
import logging
import math
import os
import re
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from mcap_ros2.writer import Writer

from ..errors import RunDirError, ScenarioError
from ..run.record import EVENTS_FILE, RunRecord
from .msgdefs import MSGDEFS

__all__ = ["export_mcap", "topic_name", "FRAME_ID", "quaternion_from_yaw"]

log = logging.getLogger(__name__)

FRAME_ID = "map"
"""The frame of every pose and marker: the workspace frame of the scenario."""

_NS = 1_000_000_000
_REGION_HEIGHT = 0.02  # m: regions are drawn as flat cylinders
_CIRCLE_POINTS = 96  # the workspace boundary as a closed line strip


def topic_name(*parts: str) -> str:
    """A valid ROS 2 topic from name parts: ``("agent_1", "pose")`` -> ``/agent_1/pose``.

    Characters other than letters, digits and ``_`` become ``_``; a part that would start
    with a digit gets a leading ``_`` (ROS 2 forbids tokens starting with a digit).

    Parameters
    ----------
    parts
        The tokens of the name.
    """
    tokens = []
    for p in parts:
        tok = re.sub(r"[^A-Za-z0-9_]", "_", p) or "_"
        if tok[0].isdigit():
            tok = "_" + tok
        tokens.append(tok)
    return "/" + "/".join(tokens)


def _agent_ns(agent: str) -> str:
    return f"agent_{agent}"


def quaternion_from_yaw(theta: float) -> dict[str, float]:
    """The unit quaternion of a rotation by ``theta`` (rad) about z.

    Parameters
    ----------
    theta
        Heading (rad), counter-clockwise from x.
    """
    return {"x": 0.0, "y": 0.0, "z": math.sin(theta / 2), "w": math.cos(theta / 2)}


_IDENTITY = {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}


def _stamp(ns: int) -> dict[str, int]:
    return {"sec": ns // _NS, "nanosec": ns % _NS}


def _ns(t: float) -> int:
    return int(round(t * _NS))


def _header(ns: int) -> dict[str, Any]:
    return {"stamp": _stamp(ns), "frame_id": FRAME_ID}


def _pose(ns: int, x: float, y: float, q: dict[str, float]) -> dict[str, Any]:
    return {
        "header": _header(ns),
        "pose": {"position": {"x": x, "y": y, "z": 0.0}, "orientation": q},
    }


@dataclass(frozen=True)
class _Msg:
    ns: int
    topic: str
    datatype: str
    message: Any


def _headings(run: RunRecord) -> dict[str, np.ndarray]:
    """``agent -> theta`` (rad) per row, from trajectory.csv's ``theta`` column (agents whose
    column is empty have no entry)."""
    out = {}
    for a, tr in run.trajectories.items():
        th = getattr(tr, "theta", None)
        if th is not None:
            out[a] = np.asarray(th, dtype=float)
    return out  # load_run reads the theta column (None for a robot without a heading)


def _poses(run: RunRecord, agent: str, theta: np.ndarray | None) -> Iterator[_Msg]:
    tr = run.trajectories[agent]
    topic = topic_name(_agent_ns(agent), "pose")
    for k in range(len(tr)):
        q = quaternion_from_yaw(float(theta[k])) if theta is not None else _IDENTITY
        ns = _ns(float(tr.t[k]))
        yield _Msg(
            ns,
            topic,
            "geometry_msgs/msg/PoseStamped",
            _pose(ns, float(tr.x[k]), float(tr.y[k]), q),
        )


def _region_centres(run: RunRecord) -> dict[str, tuple[float, float]]:
    out = {}
    for r in run.scenario.get("regions", []) or []:
        try:
            out[str(r["name"])] = (float(r["center"][0]), float(r["center"][1]))
        except (KeyError, TypeError, IndexError, ValueError):
            continue
    return out


def _plans(run: RunRecord) -> Iterator[_Msg]:
    centres = _region_centres(run)
    for ev in run.events:
        if ev["type"] not in ("plan_initial", "plan_changed"):
            continue
        plan = ev.get("plan")
        if not isinstance(plan, dict):
            continue
        names = [*(plan.get("prefix") or []), *(plan.get("suffix") or [])]
        ns = _ns(ev["t"])
        poses = [_pose(ns, *centres[n], _IDENTITY) for n in names if n in centres]
        yield _Msg(
            ns,
            topic_name(_agent_ns(str(ev["agent"])), "plan"),
            "nav_msgs/msg/Path",
            {"header": _header(ns), "poses": poses},
        )


def _marker(ns: int, space: str, ident: int, kind: int, **fields: Any) -> dict[str, Any]:
    m: dict[str, Any] = {
        "header": _header(ns),
        "ns": space,
        "id": ident,
        "type": kind,
        "action": 0,
        "pose": {"position": {"x": 0.0, "y": 0.0, "z": 0.0}, "orientation": _IDENTITY},
        "scale": {"x": 1.0, "y": 1.0, "z": 1.0},
        "color": {"r": 0.5, "g": 0.5, "b": 0.5, "a": 1.0},
        "lifetime": {"sec": 0, "nanosec": 0},
        "frame_locked": False,
        "points": [],
        "colors": [],
        "texture_resource": "",
        "texture": {"header": _header(0), "format": "", "data": []},
        "uv_coordinates": [],
        "text": "",
        "mesh_resource": "",
        "mesh_file": {"filename": "", "data": []},
        "mesh_use_embedded_materials": False,
    }
    m.update(fields)
    return m


def _regions(run: RunRecord) -> Iterator[_Msg]:
    """The workspace boundary and the regions, once, at the start of the run."""
    ns = _ns(run.t_start)
    markers = []
    ws = run.scenario.get("workspace")
    if isinstance(ws, dict) and "center" in ws and "radius" in ws:
        (cx, cy), r = (float(v) for v in ws["center"]), float(ws["radius"])
        angles = np.linspace(0.0, 2 * math.pi, _CIRCLE_POINTS + 1)
        points = [{"x": cx + r * math.cos(a), "y": cy + r * math.sin(a), "z": 0.0} for a in angles]
        markers.append(
            _marker(
                ns,
                "workspace",
                0,
                4,  # LINE_STRIP
                scale={"x": 0.02, "y": 0.0, "z": 0.0},
                color={"r": 0.25, "g": 0.25, "b": 0.25, "a": 1.0},
                points=points,
            )
        )
    for k, reg in enumerate(run.scenario.get("regions", []) or []):
        try:
            name = str(reg["name"])
            x, y = float(reg["center"][0]), float(reg["center"][1])
            rr = float(reg["radius"])
        except (KeyError, TypeError, IndexError, ValueError):
            continue
        at = {"position": {"x": x, "y": y, "z": 0.0}, "orientation": _IDENTITY}
        markers.append(
            _marker(
                ns,
                "regions",
                k,
                3,  # CYLINDER
                pose=at,
                scale={"x": 2 * rr, "y": 2 * rr, "z": _REGION_HEIGHT},
                color={"r": 0.6, "g": 0.6, "b": 0.6, "a": 0.5},
            )
        )
        label = {"position": {"x": x, "y": y, "z": 0.1}, "orientation": _IDENTITY}
        markers.append(
            _marker(
                ns,
                "region_labels",
                k,
                9,  # TEXT_VIEW_FACING
                pose=label,
                scale={"x": 0.0, "y": 0.0, "z": 0.15},
                color={"r": 0.1, "g": 0.1, "b": 0.1, "a": 1.0},
                text=name,
            )
        )
    yield _Msg(ns, "/regions", "visualization_msgs/msg/MarkerArray", {"markers": markers})


def _formation(run: RunRecord, name: str) -> Iterator[_Msg]:
    tr = run.formations[name]
    mu, rho, h = (topic_name("formation", name, v) for v in ("mu", "rho", "h"))
    for k in range(len(tr)):
        ns = _ns(float(tr.t[k]))
        yield _Msg(ns, mu, "std_msgs/msg/Float64", {"data": float(tr.mu[k])})
        yield _Msg(ns, rho, "std_msgs/msg/Float64", {"data": float(tr.rho[k])})
        yield _Msg(ns, h, "std_msgs/msg/Bool", {"data": bool(tr.h[k])})


def _events(run: RunRecord) -> Iterator[_Msg]:
    """Each line of events.jsonl as it is, stamped with its ``t``."""
    path = run.run_dir / EVENTS_FILE
    lines = [ln for ln in path.read_text(encoding="utf-8").splitlines() if ln.strip()]
    if len(lines) != len(run.events):  # load_run accepted the file, so this is not expected
        raise RunDirError(f"{path}: {len(lines)} lines but {len(run.events)} events")
    for line, ev in zip(lines, run.events, strict=True):
        yield _Msg(_ns(ev["t"]), "/events", "std_msgs/msg/String", {"data": line})


def _messages(run: RunRecord) -> Iterator[_Msg]:
    """Every message in time order, generated lazily (a long run has millions of rows).

    Each source is already in time order; :func:`heapq.merge` interleaves them and keeps
    same-time messages in the order of the sources (regions, plans, poses, formation
    errors, events).
    """
    theta = _headings(run)
    sources = [
        _regions(run),
        _plans(run),
        *(_poses(run, a, theta.get(a)) for a in run.trajectories),
        *(_formation(run, name) for name in run.formations),
        _events(run),
    ]
    return heapq.merge(*sources, key=lambda m: m.ns)


def export_mcap(run_dir: str | os.PathLike[str], path: str | os.PathLike[str]) -> Path:
    """Write the run in ``run_dir`` as a ROS 2 bag in MCAP at ``path``.

    Parameters
    ----------
    run_dir
        A run directory (docs/outputs.md): read with :func:`mascot.run.read.load_run`.
    path
        The MCAP file to write; its name must end in ``.mcap`` (that is how ``ros2 bag
        play`` and Foxglove recognise it). Parent directories are created.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    RunDirError
        The run directory is missing or malformed (one line naming file and reason).
    ScenarioError
        ``path`` does not end in ``.mcap``.
    """
    out = Path(path)
    if out.suffix != ".mcap":
        raise ScenarioError("--mcap", "", f"{out}: the file name must end in .mcap")
    from ..run.read import load_run  # the one function of export that reads a run directory

    run = load_run(run_dir)
    msgs = _messages(run)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".tmp")
    counts: dict[str, int] = {}
    try:
        with open(tmp, "wb") as fh:
            writer = Writer(fh)
            schemas = {dt: writer.register_msgdef(dt, text) for dt, text in MSGDEFS.items()}
            writer.add_metadata(
                "mascot",
                {
                    "scenario": str(run.scenario.get("name", "")),
                    "frame_id": FRAME_ID,
                    "clock": "simulated: t seconds after the epoch",
                    "dt": json.dumps(run.dt),
                },
            )
            for m in msgs:
                seq = counts.get(m.topic, 0)
                counts[m.topic] = seq + 1
                writer.write_message(
                    m.topic,
                    schemas[m.datatype],
                    m.message,
                    log_time=m.ns,
                    publish_time=m.ns,
                    sequence=seq,
                )
            writer.finish()
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, out)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    log.info("wrote %s: %d messages on %d topics", out, sum(counts.values()), len(counts))
    return out
