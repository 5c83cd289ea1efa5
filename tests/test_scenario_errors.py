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


# ------------------------------------------------------------------ ranges (finite, positive)


def _set(key: str, old: str, new: str):
    """Replace ``key = old`` by ``key = new`` (the first occurrence)."""
    return lambda s: s.replace(f"{key} = {old}", f"{key} = {new}", 1)


def _controller(line: str):
    return lambda s: s + f"\n[controller]\n{line}\n"


RANGE_CASES = [
    (
        "comm_radius nan",
        _set("comm_radius", "1.0", "nan"),
        "comm_radius: must be a finite number, got nan",
    ),
    ("comm_radius 0", _set("comm_radius", "1.0", "0.0"), "comm_radius: must be > 0, got 0.0"),
    ("horizon inf", _set("horizon", "10.0", "inf"), "horizon: must be a finite number, got inf"),
    (
        "horizon 1e999",
        _set("horizon", "10.0", "1e999"),
        "horizon: must be a finite number, got inf",
    ),
    ("horizon negative", _set("horizon", "10.0", "-5.0"), "horizon: must be > 0, got -5.0"),
    ("dwell_time 0", _set("dwell_time", "0.1", "0"), "dwell_time: must be > 0, got 0"),
    (
        "workspace radius nan",
        _set("radius", "3.0", "nan"),
        "workspace.radius: must be a finite number",
    ),
    ("workspace radius huge", _set("radius", "3.0", "1e308"), "workspace.radius: must be <= 10000"),
    ("workspace radius tiny", _set("radius", "3.0", "1e-9"), "workspace.radius: must be >= 0.001"),
    (
        "workspace centre inf",
        lambda s: s.replace("center = [0.0, 0.0]", "center = [0.0, -inf]", 1),
        "workspace.center[1]: must be a finite number, got -inf",
    ),
    (
        "region centre nan",
        lambda s: s.replace("center = [-1.0, 0.0]", "center = [nan, 0.0]", 1),
        "regions[0].center[0] (A): must be a finite number, got nan",
    ),
    (
        "region radius 0",
        _set("radius", "0.3", "0.0"),
        "regions[0].radius (A): must be >= 0.001, got 0.0",
    ),
    (
        "start nan",
        lambda s: s.replace("start = [0.0, -1.0]", "start = [nan, -1.0]"),
        "agents[0].start[0] (agent 1): must be a finite number",
    ),
    (
        "rho0 nan",
        _set("rho0", "4.0", "nan"),
        "requests[1].rho0 (request F21): must be a finite number",
    ),
    (
        "rho0 inf",
        _set("rho0", "4.0", "inf"),
        "requests[1].rho0 (request F21): must be a finite number",
    ),
    (
        "rho_inf inf",
        _set("rho_inf", "0.01", "inf"),
        "requests[1].rho_inf (request F21): must be a finite",
    ),
    (
        "rate nan",
        _set("rate", "2.0", "nan"),
        "requests[1].rate (request F21): must be a finite number",
    ),
    (
        "rate absurd",
        _set("rate", "2.0", "1e300"),
        "requests[1].rate (request F21): must be <= 1000",
    ),
    (
        "gain nan",
        lambda s: s.replace("rate = 2.0", "rate = 2.0\ngain = nan"),
        "requests[1].gain (request F21): must be a finite number",
    ),
    (
        "gain 0",
        lambda s: s.replace("rate = 2.0", "rate = 2.0\ngain = 0"),
        "requests[1].gain (request F21): must be > 0, got 0",
    ),
    (
        "offset inf",
        lambda s: s.replace("offset = [0.3, 0.0]", "offset = [inf, 0.0]"),
        "requests[1].offset[0] (request F21): must be a finite number",
    ),
    (
        "trigger at nan",
        lambda s: s.replace('kind = "service"', 'kind = "service"\ntrigger = { at = nan }'),
        "requests[0].trigger.at (request S12): must be a finite number",
    ),
    (
        "trigger at negative",
        lambda s: s.replace('kind = "service"', 'kind = "service"\ntrigger = { at = -1.0 }'),
        "requests[0].trigger.at (request S12): must be >= 0, got -1.0",
    ),
    ("k 0", _controller("k = 0"), "controller.k: must be > 1, got 0"),
    ("k nan", _controller("k = nan"), "controller.k: must be a finite number, got nan"),
    ("k huge", _controller("k = 1e308"), "controller.k: must be <= 1000"),
    (
        "k string",
        _controller('k = "fast"'),
        'controller.k: must be a number in (1, 1000] or "auto"',
    ),
    ("speed 0", _controller("speed = 0.0"), "controller.speed: must be > 0, got 0.0"),
    ("speed inf", _controller("speed = inf"), "controller.speed: must be a finite number"),
    ("speed absurd", _controller("speed = 1e9"), "controller.speed: must be <= 1000"),
    (
        "slow_radius nan",
        _controller("slow_radius = nan"),
        "controller.slow_radius: must be a finite",
    ),
    (
        "formation_gain -1",
        _controller("formation_gain = -1.0"),
        "controller.formation_gain: must be > 0",
    ),
    (
        "safety_margin huge",
        _controller("safety_margin = 1e308"),
        "controller.safety_margin: must be <= 10000",
    ),
    (
        "safety_margin wider than the workspace",
        _controller("safety_margin = 5.0"),
        "controller.safety_margin: must be < the workspace radius 3, got 5",
    ),
    (
        "safety_margin negative",
        _controller("safety_margin = -0.1"),
        "controller.safety_margin: must be >= 0",
    ),
    ("dt nan", _controller("dt = nan"), "controller.dt: must be a finite number, got nan"),
    ("dt 0", _controller("dt = 0.0"), "controller.dt: must be > 0, got 0.0"),
    (
        "suffix_weight inf",
        lambda s: s + "\n[planner]\nsuffix_weight = inf\n",
        "planner.suffix_weight: must be a finite",
    ),
    (
        "too many control periods",
        lambda s: s.replace("horizon = 10.0", "horizon = 9999.0") + "\n[controller]\ndt = 0.001\n",
        "horizon: 9999 s is 9.999e+06 control periods of 0.001 s: at most 1000000 are allowed",
    ),
]

# ------------------------------------------------------------------ strict types, names, tasks

TYPE_CASES = [
    (
        "number as string",
        _set("comm_radius", "1.0", '"1.0"'),
        "comm_radius: must be a number, got str '1.0'",
    ),
    (
        "boolean as number",
        _set("comm_radius", "1.0", "true"),
        "comm_radius: must be a number, got bool True",
    ),
    (
        "boolean as string",
        _controller('follower_safety = "yes"'),
        "controller.follower_safety: must be true or false, got str 'yes'",
    ),
    (
        "boolean as int",
        _controller("follower_safety = 1"),
        "controller.follower_safety: must be true or false, got int 1",
    ),
    (
        "coordinate as string",
        lambda s: s.replace("start = [0.0, -1.0]", 'start = ["0.0", -1.0]'),
        "agents[0].start[0] (agent 1): must be a number, got str '0.0'",
    ),
    (
        "empty request name",
        lambda s: s.replace('name = "S12"', 'name = ""'),
        "requests[0].name (request ): must not be empty",
    ),
    (
        "request name with a space",
        lambda s: s.replace('name = "S12"', 'name = "S 12"'),
        "requests[0].name (request S 12): request name 'S 12' must be letters, digits",
    ),
    (
        "agent id with a slash",
        lambda s: (
            s.replace('id = "1"', 'id = "a/b"')
            .replace('neighbors = ["1"]', 'neighbors = ["a/b"]')
            .replace('from = "1"', 'from = "a/b"')
            .replace('to = "1"', 'to = "a/b"')
        ),
        "agents[0].id (agent a/b): agent id 'a/b' must be letters, digits",
    ),
    (
        "empty agent id",
        lambda s: s.replace('id = "1"', 'id = ""'),
        "agents[0].id (agent ): must not be empty",
    ),
    (
        "long name",
        _set("name", '"mini"', '"' + "x" * 10001 + '"'),
        "name: longer than 10000 characters",
    ),
    (
        "long task",
        lambda s: s.replace('"GF A & GF B"', '"' + " & ".join(["GF A"] * 300) + '"'),
        "agents[0].task (agent 1): longer than 1000 characters",
    ),
    (
        "service task false",
        lambda s: s.replace('task = "F B"', 'task = "false"'),
        "requests[0].task (request S12): 'false' is unsatisfiable",
    ),
    (
        "service task unsatisfiable",
        lambda s: s.replace('task = "F B"', 'task = "F B & G !B"'),
        "requests[0].task (request S12): 'F B & G !B' is unsatisfiable",
    ),
    (
        "formation task false",
        lambda s: s.replace('task = "F C"', 'task = "false"'),
        "requests[1].task (request F21): 'false' is unsatisfiable",
    ),
    (
        "region name of operator letters",
        lambda s: s.replace('name = "C"', 'name = "GF"').replace("F C", "F GF"),
        "regions[2].name (GF): 'GF' cannot be a proposition: made of operator letters only",
    ),
    (
        "offset beyond range",
        lambda s: s.replace("offset = [0.3, 0.0]", "offset = [0.6, 0.8]"),
        "requests[1].offset (request F21): |offset| = 1 >= comm_radius = 1",
    ),
    (
        "offset no pose realises",
        lambda s: s.replace("comm_radius = 1.0", "comm_radius = 5.0").replace(
            "offset = [0.3, 0.0]", "offset = [0.0, -4.5]"
        ),
        "requests[1].offset (request F21): no position in region C, which the formation task "
        "must reach, puts the follower at p - offset inside the workspace",
    ),
    ("field named source", lambda s: 'source = "x"\n' + s, "source: unknown field"),
]

# ------------------------------------------------------------------ sizes


def _regions(n: int) -> str:
    return "".join(
        f'\n[[regions]]\nname = "Q{i}"\ncenter = [{-2.5 + 0.02 * i:.3f}, 2.5]\nradius = 0.001\n'
        for i in range(n)
    )


SIZE_CASES = [
    (
        "no regions",
        lambda s: (
            "regions = []\n"
            + s.split("[[regions]]")[0]
            + "[[agents]]"
            + s.split("[[agents]]", 1)[1]
            .replace("GF A & GF B", "true")
            .replace("F C & G !A", "true")
            .split("[[requests]]")[0]
        ),
        "regions: 0 given: between 1 and 200 are allowed",
    ),
    (
        "too many regions",
        lambda s: s + _regions(201),
        "regions: 204 given: between 1 and 200 are allowed",
    ),
    (
        "too many agents",
        lambda s: (
            s
            + "".join(
                f'\n[[agents]]\nid = "x{i}"\nstart = [0.0, 0.5]\nneighbors = []\ntask = "F A"\n'
                for i in range(63)
            )
        ),
        "agents: 65 given: between 1 and 64 are allowed",
    ),
    (
        "too many requests",
        lambda s: (
            s
            + "".join(
                f'\n[[requests]]\nname = "S{i}"\nfrom = "1"\nto = "2"\nkind = "service"\n'
                'task = "F B"\n'
                for i in range(255)
            )
        ),
        "requests: 257 given: at most 256 are allowed",
    ),
]

MORE = [(*c, None) for c in RANGE_CASES + TYPE_CASES + SIZE_CASES]


@pytest.mark.parametrize("case", MORE, ids=[c[0] for c in MORE])
def test_bad_value(tmp_path, capsys, case):
    test_bad_input(tmp_path, capsys, case)


# ------------------------------------------------------------------ the file itself


def _plan_file(path, capsys):
    code = main(["plan", str(path)])
    return code, capsys.readouterr().err.strip()


def test_directory_is_not_a_scenario(tmp_path, capsys):
    code, err = _plan_file(tmp_path, capsys)
    assert code == 2
    assert err == f"mascot: error: {tmp_path}: not a regular file (a directory, FIFO or device)"


def test_device_is_refused_before_reading(capsys):
    code, err = _plan_file("/dev/zero", capsys)
    assert code == 2
    assert err == "mascot: error: /dev/zero: not a regular file (a directory, FIFO or device)"


def test_fifo_is_refused_without_waiting_for_a_writer(tmp_path, capsys):
    import os

    fifo = tmp_path / "s.toml"
    os.mkfifo(fifo)
    code, err = _plan_file(fifo, capsys)
    assert code == 2
    assert err.endswith("not a regular file (a directory, FIFO or device)")


def test_oversized_file(tmp_path, capsys):
    from mascot.scenario import MAX_FILE_BYTES

    path = tmp_path / "big.toml"
    path.write_text(BASE + "\n#" + "x" * MAX_FILE_BYTES + "\n")
    code, err = _plan_file(path, capsys)
    assert code == 2
    assert f"exceeds the limit of {MAX_FILE_BYTES} bytes" in err and err.count("\n") == 0


def test_not_utf8(tmp_path, capsys):
    path = tmp_path / "bin.toml"
    path.write_bytes(BASE.encode() + b"\n# \xff\xfe\n")
    code, err = _plan_file(path, capsys)
    assert code == 2
    assert err.startswith(f"mascot: error: {path}: not UTF-8 text (byte ")


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("x = " + "[" * 100_000, "TOML nested too deeply"),
        ("x = " + "{a = " * 20_000, "TOML nested too deeply"),
        ("x = " + "9" * 4301, "TOML value cannot be read: "),
        ("a" + ".a" * 50_000 + " = 1", "line 1: a dotted key of more than 8 parts"),
        ('x = 1\n[a."b".c.d.e.f.g.h.i]\nx = 1', "line 2: a dotted key of more than 8 parts"),
    ],
    ids=["brackets", "braces", "huge int", "dotted key", "dotted header"],
)
def test_parser_failures_are_one_line(tmp_path, capsys, text, fragment):
    path = tmp_path / "evil.toml"
    path.write_text(text)
    code, err = _plan_file(path, capsys)
    assert code == 2
    assert err.startswith(f"mascot: error: {path}: {fragment}"), err
    assert "\n" not in err
