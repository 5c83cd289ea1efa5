"""Every kind of bad scenario: exit status 2 and one line naming file, field and reason."""

from __future__ import annotations

import subprocess
import sys

import pytest

from mascot.cli import main

BASE = """
name = "mini"
comm_radius = 1.0
dwell_time = 0.1
horizon = 10.0

[workspace]
center = [0.0, 0.0]
radius = 3.0

[[regions]]
name = "A"
center = [-1.0, 0.0]
radius = 0.3

[[regions]]
name = "B"
center = [1.0, 0.0]
radius = 0.3

[[regions]]
name = "C"
center = [0.0, 1.5]
radius = 0.3

[[agents]]
id = "1"
start = [0.0, -1.0]
neighbors = ["2"]
task = "GF A & GF B"

[[agents]]
id = "2"
start = [0.0, -2.0]
neighbors = ["1"]
task = "F C & G !A"

[[requests]]
name = "S12"
from = "1"
to = "2"
kind = "service"
task = "F B"

[[requests]]
name = "F21"
from = "2"
to = "1"
kind = "formation"
task = "F C"
offset = [0.3, 0.0]
rho0 = 4.0
rho_inf = 0.01
rate = 2.0
"""


def run_plan(tmp_path, text, capsys):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    code = main(["plan", str(path)])
    err = capsys.readouterr().err
    return code, err, str(path)


def test_base_is_valid(tmp_path, capsys):
    code, err, _ = run_plan(tmp_path, BASE, capsys)
    assert code == 0, err


CASES = [
    # (description, transformation of BASE, expected message fragment after "<file>: ")
    (
        "toml syntax",
        lambda s: s.replace("radius = 3.0", "radius = = 3.0"),
        "TOML syntax error: ",
        "line 9",
    ),
    (
        "unknown field",
        lambda s: s.replace('task = "GF A & GF B"', 'task = "GF A & GF B"\nspeeed = 2'),
        "agents[0].speeed (agent 1): unknown field",
        None,
    ),
    (
        "missing field",
        lambda s: s.replace('task = "F C & G !A"\n', ""),
        "agents[1].task (agent 2): missing field",
        None,
    ),
    (
        "wrong type",
        lambda s: s.replace("comm_radius = 1.0", 'comm_radius = "far"'),
        "comm_radius: must be a number, got str 'far'",
        None,
    ),
    (
        "spot parse",
        lambda s: s.replace('"GF A & GF B"', '"GF A & & GF B"'),
        "agents[0].task (agent 1): Spot cannot parse 'GF A & & GF B': syntax error",
        None,
    ),
    (
        "unknown proposition",
        lambda s: s.replace('"GF A & GF B"', '"GF A & GF Z"'),
        "agents[0].task (agent 1): proposition 'Z' names no region",
        None,
    ),
    (
        "next operator",
        lambda s: s.replace('"GF A & GF B"', '"GF (A & X B)"'),
        "agents[0].task (agent 1): 'GF (A & X B)' uses the next operator X",
        None,
    ),
    (
        "overlap",
        lambda s: s.replace("center = [1.0, 0.0]", "center = [-0.6, 0.0]"),
        "regions: regions A and B overlap",
        None,
    ),
    (
        "region outside",
        lambda s: s.replace("center = [0.0, 1.5]", "center = [0.0, 2.8]"),
        "regions[2] (C): not strictly inside the workspace",
        None,
    ),
    (
        "bad region name",
        lambda s: s.replace('name = "C"', 'name = "G"'),
        "regions[2].name (G): 'G' cannot be a proposition",
        None,
    ),
    (
        "start outside",
        lambda s: s.replace("start = [0.0, -2.0]", "start = [0.0, -3.5]"),
        "agents[1].start (agent 2): [0.0, -3.5] lies outside the workspace",
        None,
    ),
    (
        "unknown neighbour",
        lambda s: s.replace('neighbors = ["2"]', 'neighbors = ["2", "9"]'),
        "agents[0].neighbors (agent 1): neighbour '9' does not exist",
        None,
    ),
    (
        "asymmetric neighbours",
        lambda s: s.replace('neighbors = ["1"]', "neighbors = []"),
        "agents[0].neighbors (agent 1): '2' is a neighbour of '1' but '1' is not a neighbour"
        " of '2'",
        None,
    ),
    (
        "duplicate agent",
        lambda s: s.replace('id = "2"', 'id = "1"'),
        "agents[1].id: duplicate agent id '1'",
        None,
    ),
    (
        "request between non-neighbours",
        lambda s: s.replace('neighbors = ["2"]', "neighbors = []").replace(
            'neighbors = ["1"]', "neighbors = []"
        ),
        "requests[0] (request S12): agents '1' and '2' are not neighbours",
        None,
    ),
    (
        "request unknown agent",
        lambda s: s.replace('to = "2"', 'to = "5"'),
        "requests[0].to (request S12): agent '5' does not exist",
        None,
    ),
    (
        "service not co-safe",
        lambda s: s.replace('task = "F B"', 'task = "G B"'),
        "requests[0].task (request S12): 'G B' is not co-safe (sc-LTL)",
        None,
    ),
    (
        "rho0 <= 0",
        lambda s: s.replace("rho0 = 4.0", "rho0 = 0.0"),
        "requests[1].rho0 (request F21): must be > 0, got 0.0",
        None,
    ),
    (
        "rho_inf <= 0",
        lambda s: s.replace("rho_inf = 0.01", "rho_inf = -1.0"),
        "requests[1].rho_inf (request F21): must be > 0, got -1.0",
        None,
    ),
    (
        "rho_inf >= rho0",
        lambda s: s.replace("rho_inf = 0.01", "rho_inf = 5.0"),
        "requests[1].rho_inf (request F21): must be < rho0 = 4.0, got 5.0",
        None,
    ),
    (
        "rate <= 0",
        lambda s: s.replace("rate = 2.0", "rate = 0.0"),
        "requests[1].rate (request F21): must be > 0, got 0.0",
        None,
    ),
    (
        "formation without offset",
        lambda s: s.replace("offset = [0.3, 0.0]\n", ""),
        "requests[1].offset (request F21): missing field (required for a formation)",
        None,
    ),
    (
        "service with formation field",
        lambda s: s.replace('task = "F B"', 'task = "F B"\nrho0 = 1.0'),
        "requests[0].rho0 (request S12): only a formation request takes this field",
        None,
    ),
    (
        "bad kind",
        lambda s: s.replace('kind = "service"', 'kind = "help"'),
        "requests[0].kind (request S12): Input should be 'service' or 'formation'",
        None,
    ),
    (
        "control period too long",
        lambda s: s + "\n[controller]\ndt = 0.05\n",
        "controller.dt: must be <= 0.01, got 0.05",
        None,
    ),
    (
        "infeasible task",
        lambda s: s.replace('"F C & G !A"', '"F A & G !A"'),
        "agents[1].task (agent 2): task 'F A & G !A' is infeasible: no accepting run exists",
        None,
    ),
]


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_bad_input(tmp_path, capsys, case):
    _, transform, fragment, extra = case
    text = transform(BASE)
    assert text != BASE
    code, err, path = run_plan(tmp_path, text, capsys)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"mascot: error: {path}: " + fragment), lines[0]
    if extra:
        assert extra in lines[0]


def test_missing_file(tmp_path, capsys):
    code = main(["plan", str(tmp_path / "nope.toml")])
    assert code == 2
    assert (
        capsys.readouterr().err.strip() == f"mascot: error: {tmp_path / 'nope.toml'}: no such file"
    )


def test_console_script_exit_status_and_no_traceback(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(BASE.replace("GF A", "GF Q"))
    exe = [sys.executable, "-m", "mascot.cli", "plan", str(path)]
    res = subprocess.run(exe, capture_output=True, text=True)
    assert res.returncode == 2
    assert "Traceback" not in res.stderr
    assert "proposition 'Q' names no region" in res.stderr


def test_import_without_spot_says_how_to_get_it():
    code = "import sys; sys.modules['spot'] = None; import mascot"
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode != 0
    last = res.stderr.strip().splitlines()[-1]
    assert "SpotUnavailableError" in last
    assert "pip install spottl" in last and "conda-forge" in last


def test_infeasible_task_in_run_names_the_field(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text(BASE.replace('"F C & G !A"', '"F A & G !A"'))
    code = main(["run", str(path), "--out", str(tmp_path / "out"), "--no-figures"])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert err == (
        f"mascot: error: {path}: agents[1].task (agent 2): task 'F A & G !A' is infeasible: "
        "no accepting run exists"
    )
    assert not (tmp_path / "out" / "summary.json").exists()  # nothing half-written
