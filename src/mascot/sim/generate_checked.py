"""Generated scenarios whose requests can all happen: draw, simulate, prune, check.

:func:`mascot.generate.generate` draws a scenario that is *statically* valid: every local
task, service task and formation task is feasible for the agents involved. That does not
make every request *happen*: a neighbour pair may never come within the communication
radius, a follower may be asked for a pose at the workspace boundary, a request confirmed
late may still be open at the horizon. :func:`generate_checked` therefore decides by
simulation, which is the only judge that sees the whole protocol and the dynamics:

1. draw the scenario with :func:`~mascot.generate.generate`;
2. simulate it with the deterministic in-process world and write the run files to a
   temporary directory (with horizon ``auto``, first for 60 s; while the only failures
   are requests still open, again for 120 s, then 240 s);
3. keep a request only if every round of it was sent, confirmed and finished, and (for a
   formation) its normalised error stayed below ``1 - margin`` at every sample; drop the
   others, and drop every formation whose leader or follower appears in a violation that
   verify reports;
4. repeat 2-3 until nothing is dropped (at most ``max_rounds`` rounds);
5. with ``horizon = "auto"``, set the horizon to the last finish plus a slack (rounded up
   to 5 s), simulate once more at that horizon, and accept the scenario only if every
   request finished, every funnel held and ``mascot verify`` reports no violation (a local
   task still pending at the horizon is not a violation);
6. if the scenario is still not clean, draw the next candidate (seed ``S``, attempt
   ``a``: ``generate(..., seed=S * 1000 + a)``), at most ``max_attempts`` times.

The simulation is deterministic, so the same arguments give the same file, byte for byte;
the accepted scenario records the draw's seed and the screening in its description.
"""

from __future__ import annotations

import logging
import math
import tempfile
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from ..generate import generate, to_toml
from ..scenario import parse_scenario
from .run import write_outputs
from .world import simulate

__all__ = ["ScreeningError", "Screening", "screen", "generate_checked"]

log = logging.getLogger(__name__)

#: Horizons of the search runs when the final horizon is ``auto`` (s): a request still open
#: after one is given the next before it is dropped; 240 s clears the requests of generated
#: 16-agent scenarios.
SEARCH_HORIZONS = (60.0, 120.0, 240.0)
#: Slack added to the last finish time when choosing the horizon automatically, s.
HORIZON_SLACK = 5.0
#: A formation is held when its normalised error mu/rho stays at most 1 - FUNNEL_MARGIN.
FUNNEL_MARGIN = 1e-3


class ScreeningError(RuntimeError):
    """No candidate scenario passed the screening within the allowed attempts."""


@dataclass(frozen=True)
class Screening:
    """What screening one candidate found.

    Attributes
    ----------
    data
        The scenario as TOML-ready data, with the failing requests removed.
    clean
        Every request finished, every funnel held, and verify reported no violation.
    dropped
        Names of the requests removed, with the reason for each.
    rounds
        Simulations run.
    last_finish
        Time the last request round finished in the final simulation (s), 0 if none.
    """

    data: dict[str, Any]
    clean: bool
    dropped: dict[str, str] = field(default_factory=dict)
    rounds: int = 0
    last_finish: float = 0.0


_NEVER_SENT = "never sent (the pair never met within range)"
_NEVER_CONFIRMED = "never confirmed"
_UNFINISHED = "not finished before the horizon"
_OPEN = (_NEVER_SENT, _NEVER_CONFIRMED, _UNFINISHED)


def _failing_requests(scenario: Any, result: Any, run_dir: Path) -> tuple[dict[str, str], float]:
    """Requests that did not happen in full, and the last finish time of those that did."""
    from ..verify import verify_run

    bad: dict[str, str] = {}
    last = 0.0
    kinds = {r.name: r for r in scenario.requests}
    for entry in result.requests:
        name = entry["name"]
        if entry["sent_at"] is None:
            bad.setdefault(name, _NEVER_SENT)
        elif entry["confirmed_at"] is None:
            bad.setdefault(name, _NEVER_CONFIRMED)
        elif entry["finished_at"] is None:
            bad.setdefault(name, _UNFINISHED)
        else:
            last = max(last, float(entry["finished_at"]))
    for name, spec in kinds.items():
        if spec.kind != "formation":
            continue
        worst = (result.summary.max_normalised_error or {}).get(f"{spec.from_}->{spec.to}", 0.0)
        if not math.isfinite(worst) or worst > 1.0 - FUNNEL_MARGIN:
            bad.setdefault(name, f"left its funnel (max mu/rho = {worst:.3f})")
    for e in result.events:
        if e["type"] in ("funnel_restarted", "safety_override") and e.get("request") in kinds:
            bad.setdefault(e["request"], f"{e['type']} at {e['t']:.2f} s")
    report = verify_run(run_dir)
    involved = {v.agent for v in report.violations}
    for name, spec in kinds.items():
        if spec.kind == "formation" and {spec.from_, spec.to} & involved:
            what = sorted({v.what for v in report.violations if v.agent in (spec.from_, spec.to)})
            bad.setdefault(name, "verify: " + ", ".join(what))
    if report.violations and not bad:
        # A violation no request explains: the candidate as a whole is rejected.
        bad["*"] = "verify: " + ", ".join(sorted({v.what for v in report.violations}))
    return bad, last


def _simulate(data: dict[str, Any], tmp: Path, k: int) -> tuple[Any, Any, Path]:
    scenario = parse_scenario(tomllib.loads(to_toml(data)), source=f"<candidate {k}>")
    result = simulate(scenario)
    out = tmp / f"round{k}"
    write_outputs(result, out, figures=False)
    return scenario, result, out


def screen(
    data: dict[str, Any], *, horizon: float | Literal["auto"] = "auto", max_rounds: int = 5
) -> Screening:
    """Simulate a drawn scenario, removing the requests that do not happen (steps 2-5).

    Parameters
    ----------
    data
        A scenario as returned by :func:`mascot.generate.generate` (not modified).
    horizon
        The final horizon in seconds, or ``"auto"`` to choose it from the last finish.
    max_rounds
        At most this many simulations while pruning.

    Returns
    -------
    Screening
        The pruned scenario and whether it is clean.
    """
    data = {**data, "requests": list(data.get("requests", []))}
    # Search horizons: a run is cut short (and the cost of a long horizon avoided) when
    # every request already finished; a request still open is given a longer run before
    # it is dropped. A fixed horizon is the only search horizon.
    search = list(SEARCH_HORIZONS) if horizon == "auto" else [float(horizon)]
    level = 0
    dropped: dict[str, str] = {}
    rounds = 0
    last = 0.0
    with tempfile.TemporaryDirectory(prefix="mascot-screen-") as tmp:
        bad: dict[str, str] = {}
        while rounds < max_rounds:
            rounds += 1
            data["horizon"] = search[level]
            scenario, result, out = _simulate(data, Path(tmp), rounds)
            bad, last = _failing_requests(scenario, result, out)
            if not bad or "*" in bad:
                break
            open_only = all(v in _OPEN for v in bad.values())
            if open_only and level + 1 < len(search):
                level += 1
                continue
            dropped.update(bad)
            data["requests"] = [r for r in data["requests"] if r["name"] not in bad]
            log.info("screening round %d: dropped %s", rounds, ", ".join(sorted(bad)))
        if horizon == "auto" and not bad:
            chosen = float(max(10.0, 5.0 * math.ceil((last + HORIZON_SLACK) / 5.0)))
            if chosen != data["horizon"]:
                data["horizon"] = chosen
                rounds += 1
                scenario, result, out = _simulate(data, Path(tmp), rounds)
                bad, last = _failing_requests(scenario, result, out)
    if "*" in bad:
        dropped["*"] = bad["*"]
    return Screening(data=data, clean=not bad, dropped=dropped, rounds=rounds, last_finish=last)


def generate_checked(
    agents: int,
    regions: int,
    seed: int,
    *,
    horizon: float | Literal["auto"] = "auto",
    max_attempts: int = 5,
    max_rounds: int = 5,
    progress: Callable[[str], None] | None = None,
    **options: Any,
) -> dict[str, Any]:
    """A generated scenario in which every request happens (module docstring, steps 1-6).

    Parameters
    ----------
    agents, regions, seed
        As for :func:`mascot.generate.generate`.
    horizon
        Final horizon in seconds, or ``"auto"``.
    max_attempts
        Candidates drawn at most (attempt ``a`` uses seed ``seed * 1000 + a``; attempt 0
        uses ``seed`` itself).
    max_rounds
        Simulations per candidate while pruning.
    progress
        Called with one line per simulated candidate (for the command line).
    **options
        Passed to :func:`mascot.generate.generate` (e.g. ``comm_radius``,
        ``service_probability``, ``formation_probability``).

    Returns
    -------
    dict
        The accepted scenario as TOML-ready data.

    Raises
    ------
    ScreeningError
        When no candidate is clean after ``max_attempts`` draws.
    """
    reasons = []
    for attempt in range(max_attempts):
        draw_seed = seed if attempt == 0 else seed * 1000 + attempt
        data = generate(agents, regions, draw_seed, **options)
        s = screen(data, horizon=horizon, max_rounds=max_rounds)
        if progress is not None:
            progress(
                f"candidate {attempt + 1}: {len(s.data['requests'])} requests kept, "
                f"{len(s.dropped)} dropped, {s.rounds} simulations, "
                + ("clean" if s.clean else "rejected")
            )
        if s.clean:
            out = s.data
            note = (
                f"; screened by simulation (draw seed {draw_seed}, {len(s.dropped)} requests "
                f"dropped, {s.rounds} simulations)"
            )
            out["description"] = str(out.get("description", "")) + note
            return out
        reasons.append(f"seed {draw_seed}: " + "; ".join(f"{k}: {v}" for k, v in s.dropped.items()))
    raise ScreeningError(
        f"no clean scenario in {max_attempts} candidates ({' | '.join(reasons)[:500]})"
    )
