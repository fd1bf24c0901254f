"""A corpus of malformed configs and bad command lines: each exits 2 with one line naming the key.

Every case runs the real command (``cosim.cli.main``, what the installed ``cosim`` calls) with its
output captured in this process: the start-up of a new interpreter for each of some fifty cases
was two thirds of this file's time. ``test_a_subprocess_gives_the_same_lines`` runs cases as a
user would, as ``python -m cosim.cli`` in a subprocess, and checks that they print the same.
"""

import pathlib
import subprocess
import sys

import pytest

from tests.conftest import cosim_in_process

ROOT = pathlib.Path(__file__).resolve().parents[2]
FIG6 = (ROOT / "experiments" / "paper" / "fig6.toml").read_text()
GOOD = FIG6  # a valid config to break in one place at a time


def replace(old: str, new: str) -> str:
    assert old in GOOD, old
    return GOOD.replace(old, new, 1)


CONFIGS = {
    # (file content, text the message must contain: the offending key)
    "unknown top-level key": ("speed = 3\n" + GOOD, "unknown key 'speed'"),
    "unknown key in a section, with a suggestion": (replace("gain = 0.5", "gian = 0.5"), "did you mean 'gain'"),
    "unknown section": (GOOD + "\n[radio]\npower = 1\n", "'radio'"),
    "string for a float": (replace("duration_s = 500.0", 'duration_s = "long"'), "time.duration_s"),
    # the strict base converts nothing silently (true was a 1 s run, "yes" was true)
    "boolean for a float": (replace("duration_s = 500.0", "duration_s = true"), "time.duration_s"),
    "number as a string": (replace("duration_s = 500.0", 'duration_s = "500"'), "time.duration_s"),
    "string for a boolean": (replace("enabled = true", 'enabled = "yes"'), "detection.enabled"),
    "strings as a position": (replace("[7, 0], [7, -20]", '["7", "0"], [7, -20]'), "swarm.positions_m"),
    "booleans as a position": (replace("[7, 0], [7, -20]", "[true, 0], [7, -20]"), "swarm.positions_m"),
    "float for an integer": (GOOD + "\n[output]\nrow_group_rows = 1000.5\n", "output.row_group_rows"),
    "negative period": (replace("control_period_s = 1.0", "control_period_s = -1.0"), "time.control_period_s"),
    "zero period": (replace("control_period_s = 1.0", "control_period_s = 0.0"), "time.control_period_s"),
    "nan": (replace("alpha = 1e-5", "alpha = nan"), "channel.alpha"),
    "infinity": (replace("avoid_outer_m = 20.0", "avoid_outer_m = inf"), "controller.movement.avoid_outer_m"),
    "probability above 1": (
        replace("reception_threshold = 0.94", "reception_threshold = 1.2"),
        "channel.reception_threshold",
    ),
    "factor above 1": (replace("a_factor = 0.5", "a_factor = 1.5"), "jamming.a_factor"),
    "bad choice": (replace('update = "gauss_seidel"', 'update = "jacobi"'), "lockstep.update"),
    "bad turn": (replace('turn = "clockwise"', 'turn = "left"'), "controller.movement.turn"),
    "position with three numbers": (replace("[7, 0], [7, -20]", "[7, 0, 1], [7, -20]"), "swarm.positions_m[0]"),
    "no agents": (
        replace(
            "positions_m = [[7, 0], [7, -20], [0, -10], [35, -20], [58, 0], [52, 13], [52, -18]]", "positions_m = []"
        ),
        "swarm.positions_m",
    ),
    "degenerate rectangle": (replace("max_m = [75, 75]", "max_m = [25, 75]"), "jamming.areas[0].max_m"),
    "unknown area kind": (replace('kind = "rect"', 'kind = "blob"'), "jamming.areas[0]"),
    "disc without radius": (
        replace('{ kind = "rect", min_m = [25, 25], max_m = [75, 75] }', '{ kind = "disc", center_m = [50, 50] }'),
        "jamming.areas[0].radius_m",
    ),
    "not a whole number of steps": (replace("duration_s = 500.0", "duration_s = 500.5"), "time.duration_s"),
    "inner radius beyond outer": (
        replace("avoid_inner_m = 0.0", "avoid_inner_m = 25.0"),
        "controller.movement.avoid_inner_m",
    ),
    "bad name": (replace('name = "fig6"', 'name = "fig 6/x"'), "name"),
    "missing destination": (
        GOOD.replace("[destination]\nposition_m = [130, 100]\n", "[destination]\n"),
        "destination.position_m",
    ),
    "negative seed": (replace("seed = 0", "seed = -1"), "seed"),
    "float seed": (replace("seed = 0", "seed = 1.5"), "seed"),
    "jammer without the sinr channel": (GOOD + "\n[[jammers]]\nposition_m = [50, 50]\npower_dbm = 10\n", "jammers"),
    "poisson beacons without the sinr channel": (GOOD + '\n[beacon]\ntiming = "poisson"\n', "beacon.timing"),
    "jammer with a position and waypoints": (
        replace('engine = "lockstep"', 'engine = "des"') + '\n[medium]\nchannel = "sinr"\n\n[[jammers]]\n'
        "position_m = [50, 50]\nwaypoints_m = [[0, 0], [9, 9]]\nspeed_mps = 1\npower_dbm = 10\n",
        "jammers[0]",
    ),
    "jammer behaviour unknown": (
        replace('engine = "lockstep"', 'engine = "des"') + '\n[medium]\nchannel = "sinr"\n\n[[jammers]]\n'
        'position_m = [50, 50]\npower_dbm = 10\nbehaviour = "sweep"\n',
        "jammers[0].behaviour",
    ),
    "unknown mac": (GOOD + '\n[medium]\nmac = "tdma"\n', "medium.mac"),
    "csma exponents in the wrong order": (GOOD + "\n[medium.csma]\nmin_be = 6\nmax_be = 4\n", "medium.csma"),
    "not TOML": ("name = [\n", "not valid TOML"),
    "empty file": ("", "file is empty"),
    "binary file": (b"\x89PNG\r\n\x1a\n\x00\xff", "not a UTF-8"),
}


def cosim_subprocess(*args, cwd=ROOT):
    return subprocess.run([sys.executable, "-m", "cosim.cli", *map(str, args)], capture_output=True, text=True, cwd=cwd)


def cosim(*args, cwd=ROOT):
    return cosim_in_process(*args, cwd=cwd)


def check(r, needle):
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    lines = [ln for ln in r.stderr.splitlines() if not ln.startswith("cosim: warning:")]
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("cosim: error: ")
    assert needle in lines[0], lines[0]
    assert "Traceback" not in r.stderr


def test_corpus_is_large_enough():
    assert len(CONFIGS) + len(COMMAND_LINES) >= 20


@pytest.mark.slow
@pytest.mark.parametrize(
    "kind, case",
    [
        ("config", "nan"),
        ("config", "binary file"),
        ("line", "unknown command"),
        ("line", "set unknown key"),
        ("line", "out is a file"),
    ],
)
def test_a_subprocess_gives_the_same_lines(tmp_path, kind, case):
    if kind == "config":
        content, _ = CONFIGS[case]
        f = tmp_path / "bad.toml"
        f.write_bytes(content if isinstance(content, bytes) else content.encode())
        args = ["run", f, "--out", tmp_path / "out"]
    else:
        args = COMMAND_LINES[case][0]
    a, b = cosim(*args), cosim_subprocess(*args)
    assert (a.returncode, a.stdout, a.stderr) == (b.returncode, b.stdout, b.stderr)


@pytest.mark.parametrize("case", sorted(CONFIGS))
def test_malformed_config(tmp_path, case):
    content, needle = CONFIGS[case]
    f = tmp_path / "bad.toml"
    f.write_bytes(content if isinstance(content, bytes) else content.encode())
    r = cosim("run", f, "--out", tmp_path / "out")
    check(r, needle)
    assert str(f) in r.stderr  # names the file
    assert not (tmp_path / "out").exists()  # nothing half-written


COMMAND_LINES = {
    "no such file": (["run", "missing.toml"], "missing.toml: no such file"),
    "directory as config": (["run", "experiments"], "is a directory"),
    "path through a file": (["run", "README.md/x.toml"], "README.md/x.toml"),
    "set without =": (["run", "experiments/paper/fig6.toml", "--set", "seed"], "dotted.key=value"),
    "set with empty key": (["run", "experiments/paper/fig6.toml", "--set", "=3"], "empty key"),
    "set unknown key": (
        ["run", "experiments/paper/fig6.toml", "--set", "time.duraton_s=3"],
        "did you mean 'duration_s'",
    ),
    "set wrong type": (["run", "experiments/paper/fig6.toml", "--set", "time.duration_s=[1,2]"], "time.duration_s"),
    "set into a value": (["run", "experiments/paper/fig6.toml", "--set", "seed.x=1"], "not a section"),
    "seed not a number": (["run", "experiments/paper/fig6.toml", "--seed", "x"], "--seed"),
    "negative seed": (["run", "experiments/paper/fig6.toml", "--seed", "-1"], "--seed"),
    "unknown engine": (["run", "experiments/paper/fig6.toml", "--engine", "ns3"], "--engine"),
    "unknown option": (["run", "experiments/paper/fig6.toml", "--fast"], "--fast"),
    "unknown command": (["simulate"], "simulate"),
    "missing argument": (["run"], "CONFIG"),
    "out is a file": (["run", "experiments/paper/fig6.toml", "--out", "README.md"], "--out README.md"),
}


@pytest.mark.parametrize("case", sorted(COMMAND_LINES))
def test_bad_command_line(case):
    args, needle = COMMAND_LINES[case]
    check(cosim(*args), needle)


def test_out_folder_that_cannot_be_written(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    r = cosim("run", ROOT / "experiments/paper/fig6.toml", "--out", blocker / "sub")
    check(r, "cannot write there")


def test_out_folder_holding_a_run(tmp_path):
    (tmp_path / "run.json").write_text("{}")
    check(cosim("run", ROOT / "experiments/paper/fig6.toml", "--out", tmp_path), "--overwrite")


def test_validate_lists_every_problem(tmp_path):
    f = tmp_path / "two.toml"
    f.write_text(replace("seed = 0", "seed = -1").replace("gain = 0.5", "gain = -2"))
    r = cosim("validate", f)
    assert r.returncode == 2
    errs = [ln for ln in r.stderr.splitlines() if ln.startswith("cosim: error:")]
    assert len(errs) == 2 and any("seed" in e for e in errs) and any("gradient.gain" in e for e in errs)


def test_warnings_for_suspicious_set_ups(tmp_path):
    f = tmp_path / "w.toml"
    f.write_text(replace("[7, 0], [7, -20]", "[50, 50], [7, -20]").replace("duration_s = 500.0", "duration_s = 60.0"))
    r = cosim("validate", f)
    assert r.returncode == 0
    warns = [ln for ln in r.stderr.splitlines() if ln.startswith("cosim: warning:")]
    assert any("swarm.positions_m[0]" in w and "inside jamming.areas[0]" in w for w in warns)
    assert any("cannot arrive before time.duration_s" in w for w in warns)
    r = cosim("validate", ROOT / "experiments/paper/fig6.toml")
    assert r.returncode == 0 and "warning" not in r.stderr
    # the shared channel's keys on another channel are ignored, and it says so
    r = cosim(
        "validate",
        ROOT / "experiments/paper/fig6_cosim.toml",
        "--set",
        "medium.mac=aloha",
        "--set",
        "medium.csma.min_be=2",
    )
    assert r.returncode == 0 and "medium.csma: set, but only the des engine's sinr channel uses it" in r.stderr
    assert "ignored: medium.csma, medium.mac" in r.stderr
    # options for your own behaviour, given to the built-in one, are ignored, and it says so
    r = cosim("validate", ROOT / "experiments/paper/fig6_cosim.toml", "--set", "controller.behaviour_options={gain=2}")
    assert (
        r.returncode == 0
        and (
            'controller.behaviour_options: set, but the built-in "paper" behaviour takes no '
            "options (they are for your own behaviour); ignored: gain"
        )
        in r.stderr
    )
    r = cosim("validate", ROOT / "experiments/radio/fig6_sinr.toml", "--set", "engine=lockstep")
    assert (
        r.returncode == 0 and "jammers: 1 jammer(s) that emit power, but the lockstep engine has no radio" in r.stderr
    )
    from cosim.config import load_config
    from cosim.config.warnings import config_warnings

    for path in sorted((ROOT / "experiments" / "radio").glob("*.toml")):  # no radio warning on a shipped config
        assert not [w for w in config_warnings(load_config(path)) if "medium." in w or "jammers" in w], path


def _numeric_keys(model):
    """Every float or int key of the schema, dotted (the keys of optional sections included)."""
    import types
    import typing

    from cosim.config.reference import config_fields

    for key, f in config_fields(model):
        ann = f.annotation
        args = typing.get_args(ann) if typing.get_origin(ann) in (typing.Union, types.UnionType) else (ann,)
        if int in args and bool not in args:
            yield key, int
        elif float in args:
            yield key, float


@pytest.mark.slow
@pytest.mark.parametrize("base", ["paper/fig6_cosim.toml", "radio/fig6_sinr.toml"])
def test_every_numeric_key_at_extreme_values_is_a_config_or_a_config_error(base):
    """0, tiny, huge, negative and ordinary values of every number in the schema: each config is
    refused with one ConfigError or gets through everything before the run (its memory estimate
    and its scenario). Such a pass found channel.delta = 1e9 an OverflowError's traceback and
    channel.path_loss_exponent = 1e9 a run that failed at its first tick."""
    from cosim.config import ConfigError, RunConfig, load_config
    from cosim.engines.scenario import build_scenario
    from cosim.runs.capacity import check_fits

    keys = list(_numeric_keys(RunConfig))
    assert len(keys) > 60 and ("channel.delta", float) in keys and ("medium.csma.min_be", int) in keys
    refused = accepted = 0
    for key, kind in keys:
        for v in ["0", "1e-9", "1e9", "-1", "0.5", "2", "1e5"] if kind is float else ["0", "-1", "2", "100000"]:
            try:
                cfg = load_config(ROOT / "experiments" / base, ["time.duration_s=2.0", f"{key}={v}"])
                check_fits(cfg)
                build_scenario(cfg)
                accepted += 1
            except ConfigError:
                refused += 1
    assert refused > 100 and accepted > 200, (refused, accepted)  # both kinds of outcome are exercised
