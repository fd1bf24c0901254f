"""Config loading: defaults, validation messages, --set overrides, frozen objects."""

import pathlib
import re

import pydantic
import pytest

import cosim
from cosim.config import ConfigError, apply_overrides, load_config, parse_config
from tests.conftest import tiny_config

PAPER = pathlib.Path(__file__).resolve().parents[3] / "experiments" / "paper"


def test_fig6_resolves_with_authors_choices():
    cfg = load_config(PAPER / "fig6.toml")
    assert cfg.time.steps == 500
    assert cfg.lockstep.update == "gauss_seidel"
    assert cfg.controller.movement.repeat == "per_other_agent"
    assert cfg.controller.movement.destination_speed_mps == 0.2
    assert cfg.detection.reverse_factor == 1.2
    assert cfg.n_agents == 7
    assert cfg.jamming.areas[0].kind == "rect"


def test_configs_are_frozen():
    cfg = parse_config(tiny_config())
    with pytest.raises(pydantic.ValidationError):
        cfg.seed = 3
    with pytest.raises(pydantic.ValidationError):
        cfg.time.duration_s = 3.0


def test_set_overrides_types_and_nesting():
    cfg = load_config(
        PAPER / "fig6.toml",
        ["seed=7", "controller.gradient.gain=0.25", 'lockstep.update="synchronous"', "time.stop_at_rule=true"],
    )
    assert cfg.seed == 7 and cfg.controller.gradient.gain == 0.25
    assert cfg.lockstep.update == "synchronous" and cfg.time.stop_at_rule is True
    # a bare word is taken as a string
    cfg = load_config(PAPER / "fig6.toml", ["lockstep.update=synchronous"])
    assert cfg.lockstep.update == "synchronous"


@pytest.mark.parametrize(
    "overrides,needle",
    [
        (["controller.movement.turnn=1"], "unknown key 'controller.movement.turnn'; did you mean 'turn'?"),
        (["time.duration_s=-5"], "time.duration_s"),
        (["channel.reception_threshold=1.5"], "channel.reception_threshold"),
        (["seed=-1"], "seed"),
        (["time.control_period_s=0.7"], "time.duration_s: must be a whole number"),
        (["controller.movement.avoid_inner_m=30"], "controller.movement.avoid_inner_m: must be smaller"),
        (['engine="des"', "beacon.period_s=0.0001"], "beacon.period_s: must be longer"),
        (
            ["jamming.areas=[{kind='disc', center_m=[0,0], radius_m=3, active_s=[5, 2]}]"],
            "jamming.areas[0].active_s: end",
        ),
        (['lockstep.update="jacobi"'], "lockstep.update"),
        (["swarm.positions_m=[[0, nan]]"], "swarm.positions_m[0][1]"),
        (["jamming.areas=[{kind='disc', center_m=[0,0], radius_m=0}]"], "jamming.areas[0].radius_m"),
        (["jamming.areas=[{kind='rect', min_m=[5,5], max_m=[5,9]}]"], "jamming.areas[0].max_m: must exceed min_m"),
        (["jamming.areas=[{kind='blob'}]"], "jamming.areas[0]"),
    ],
)
def test_bad_values_name_file_and_key(overrides, needle):
    with pytest.raises(ConfigError) as exc:
        load_config(PAPER / "fig6.toml", overrides)
    msg = str(exc.value)
    assert str(PAPER / "fig6.toml") in msg
    assert needle in msg


def test_a_bad_overridden_value_names_the_override_not_only_the_file(tmp_path):
    """The file holds 500 s; a user told only the file's name would look there for the -1."""
    fig6 = str(PAPER / "fig6.toml")
    cases = [
        (["time.duration_s=-1"], f"{fig6}, --set time.duration_s=-1: time.duration_s: Input should be greater"),
        ({"time.duration_s": -1}, f"{fig6}, overrides['time.duration_s']: time.duration_s: Input should be"),
        (["sim.duration_s=3"], f"{fig6}, --set sim.duration_s=3: unknown key 'sim'"),
        (
            ["jamming.areas.0.min_m=[5, 5]", "jamming.areas.0.max_m=[5, 9]"],
            f"{fig6}, --set jamming.areas.0.max_m=[5, 9]: jamming.areas[0].max_m: must exceed min_m",
        ),
    ]
    for overrides, needle in cases:
        with pytest.raises(ConfigError) as exc:
            cosim.load_config(fig6, overrides)
        assert needle in str(exc.value), (overrides, str(exc.value))
    # a problem the override did not make names the file alone
    bad = tmp_path / "bad.toml"
    bad.write_text((PAPER / "fig6.toml").read_text().replace("duration_s = 500.0", "duration_s = -500.0"))
    with pytest.raises(ConfigError) as exc:
        load_config(bad, ["seed=3", "time.stop_at_rule=true"])
    assert str(exc.value) == f"{bad}: time.duration_s: Input should be greater than 0 (got -500.0)"


@pytest.mark.parametrize(
    "overrides,needle",
    [
        (["channel.delta=1e9"], "channel.delta: 2^delta overflows"),  # was an OverflowError's traceback
        (["channel.delta=1e-300"], "channel.alpha: beta = alpha (2^delta - 1) is 0"),  # 2^delta rounds to 1
        (["channel.alpha=1e300", "channel.delta=1000"], "channel.alpha: beta = alpha (2^delta - 1) is inf"),
        (["channel.path_loss_exponent=1e9"], "channel.path_loss_exponent: r0^(v + 2) overflows"),  # was a failed run
        (["channel.reception_threshold=1"], "channel.reception_threshold: the communication range"),
        (["channel.path_loss_exponent=1e-300"], "channel.reception_threshold: the communication range"),
        # the shared channel's reach at a path-loss exponent near 0 (was an OverflowError's traceback)
        (
            ['medium.channel="sinr"', "medium.sinr.path_loss_exponent=1e-9"],
            "medium.sinr: the interference reach (inf m)",
        ),
    ],
)
def test_a_channel_whose_formulas_overflow_is_refused_before_the_run(overrides, needle):
    """beta, the range R and rho(r) are powers of these parameters: values for which they overflow
    or vanish are one line naming the key, not an OverflowError or an empty or infinite range."""
    with pytest.raises(ConfigError, match=re.escape(needle)):
        load_config(PAPER / "fig6_cosim.toml", overrides)
    # the same parameters at values the formulas carry are accepted
    load_config(
        PAPER / "fig6_cosim.toml",
        ["channel.delta=1000", "channel.path_loss_exponent=50", "channel.reception_threshold=0.999999"],
    )


def test_missing_required_section():
    d = tiny_config()
    del d["destination"]
    with pytest.raises(ConfigError, match="destination: Field required"):
        parse_config(d, "x.toml")


def test_every_problem_listed():
    d = tiny_config(time={"duration_s": -1}, seed=-3)
    with pytest.raises(ConfigError) as exc:
        parse_config(d, "x.toml")
    assert len(str(exc.value).splitlines()) == 2


@pytest.mark.parametrize("bad", ["noequals", "=3", "a..b=3"])
def test_malformed_set(bad):
    with pytest.raises(ConfigError):
        apply_overrides({}, [bad])


def test_set_into_a_value_is_refused():
    with pytest.raises(ConfigError, match="is a value, not a section"):
        apply_overrides({"seed": 1}, ["seed.x=3"])


@pytest.mark.parametrize(
    "content,needle",
    [(b"", "file is empty"), (b"name = [", "not valid TOML"), (b"\xff\xfe\x00", "not a UTF-8")],
)
def test_bad_files(tmp_path, content, needle):
    f = tmp_path / "c.toml"
    f.write_bytes(content)
    with pytest.raises(ConfigError, match=needle):
        load_config(f)


def test_missing_file_and_directory(tmp_path):
    with pytest.raises(ConfigError, match="no such file"):
        load_config(tmp_path / "nope.toml")
    with pytest.raises(ConfigError, match="is a directory"):
        load_config(tmp_path)


def test_config_doc_is_current():
    from cosim.config.reference import reference_markdown

    doc = pathlib.Path(__file__).resolve().parents[3] / "docs" / "config.md"
    assert doc.read_text() == reference_markdown()


def test_copy_data_is_a_deep_copy_of_config_data():
    import copy

    import numpy as np

    from cosim.config.raw import copy_data

    data = {"a": [1, 2.5, {"b": [True, None, "x"]}], "c": {"d": {"e": [[1], [2]]}}, "f": np.float64(0.5)}
    out = copy_data(data)
    assert out == copy.deepcopy(data) and type(out["f"]) is np.float64
    out["a"][2]["b"].append(1)
    out["c"]["d"]["e"][0].append(9)
    assert data == {"a": [1, 2.5, {"b": [True, None, "x"]}], "c": {"d": {"e": [[1], [2]]}}, "f": np.float64(0.5)}


def test_the_point_models_step_warns_near_explicit_eulers_bound():
    """fig6's linearised gradient has lam_max = 1.33 /s at the start: h = 1 s is under the warning
    (1.5), h = 2 s past the bound (2.65 > 2), and the warning says what to do."""
    from cosim.config import load_config
    from cosim.config.warnings import config_warnings, stability_margin

    cfg = load_config(PAPER / "fig6.toml")
    hl, h, lam, m = stability_margin(cfg)
    assert lam == pytest.approx(1.3266, abs=1e-3) and m == 6
    assert not [w for w in config_warnings(cfg) if "explicit Euler" in w]
    slow = load_config(PAPER / "fig6.toml", ["time.control_period_s=2.0", "time.duration_s=500.0"])
    (w,) = [w for w in config_warnings(slow) if "explicit Euler" in w]
    assert "2.65" in w and "below 0.754 s" in w and "vehicle.model" in w
    flown = load_config(PAPER / "fig6.toml", ["time.control_period_s=2.0", "time.duration_s=500.0",
                                              'vehicle.model="multirotor"'])
    assert not [w for w in config_warnings(flown) if "explicit Euler" in w]  # a vehicle is not Euler's


@pytest.mark.parametrize("override, says", [
    ("swarm.altitude_m=[1.0, 2.0]", "swarm.altitude_m: give one value, or one per agent (7), got 2"),
    ('jamming.areas=[{kind="rect", min_m=[0.0, 0.0], max_m=[1.0, 1.0], z_range_m=[5.0, 5.0]}]',
     "z_range_m: top must be above bottom"),
    ("controller.dimensions=4", "controller.dimensions"),
])
def test_altitude_keys_are_checked_with_the_key_named(override, says):
    with pytest.raises(ConfigError) as e:
        load_config(PAPER / "fig6.toml", [override])
    assert says in str(e.value)


def test_one_altitude_or_one_per_agent():
    assert load_config(PAPER / "fig6.toml", ["swarm.altitude_m=12.5"]).swarm.altitudes().tolist() == [12.5] * 7
    per = [float(k) for k in range(7)]
    assert load_config(PAPER / "fig6.toml", [f"swarm.altitude_m={per}"]).swarm.altitudes().tolist() == per


def test_a_short_entry_timeout_and_a_prior_that_never_admits_warn_from_python():
    import warnings

    from cosim.errors import ConfigWarning

    def said(*sets):
        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter("always")
            load_config(PAPER / "fig6_cosim.toml", list(sets))
        return " ".join(str(x.message) for x in w if issubclass(x.category, ConfigWarning))

    assert "1.5 x beacon.period_s" in said("beacon.period_s=1.0", "receiver.entry_timeout_s=1.2")
    assert "1.5 x beacon.period_s" not in said("beacon.period_s=1.0", "receiver.entry_timeout_s=1.5")
    assert "1.5 x beacon.period_s" not in said()  # the shipped 0.3 s at 0.2 s beacons: exactly 1.5
    assert "no link is ever admitted" in said('receiver.quality="prr"', "receiver.prr_window=5")
    assert "no link is ever admitted" not in said('receiver.quality="prr"')


def test_the_sinr_channel_takes_the_802_15_4_phy_and_says_when_a_key_leaves_it():
    import warnings

    from cosim.errors import ConfigWarning

    cfg = load_config(PAPER / "fig6.toml", ['medium.channel="sinr"'])
    assert (cfg.medium.phy, cfg.medium.bit_rate_bps, cfg.medium.overhead_bytes) == ("802.15.4-2.4ghz", 250e3, 6)
    paper = load_config(PAPER / "fig6.toml")
    assert (paper.medium.phy, paper.medium.bit_rate_bps, paper.medium.overhead_bytes) == ("none", 1e6, 0)
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        load_config(PAPER / "fig6_cosim.toml", ['medium.channel="sinr"', "medium.bit_rate_bps=1e6"])
    said = " ".join(str(x.message) for x in w if issubclass(x.category, ConfigWarning))
    assert "no longer matches a real PHY" in said and "medium.bit_rate_bps = 1e+06 (the phy's: 250000)" in said
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        load_config(PAPER / "fig6_cosim.toml", ['medium.channel="sinr"', 'medium.phy="none"',
                                                "medium.bit_rate_bps=1e6"])
    assert not any("real PHY" in str(x.message) for x in w)


def test_a_frame_on_air_is_its_bytes_and_the_phys_header(tmp_path):
    from cosim.analysis.load import load_run
    from cosim.runs.runner import run_experiment

    cfg = load_config(PAPER / "fig6_cosim.toml", ['medium.channel="sinr"', "time.duration_s=3.0",
                                                  'logging.packets="all"', "medium.propagation_delay=false",
                                                  "medium.latency_s=0.0", 'medium.jitter="none"'])
    run_experiment(cfg, tmp_path / "r")
    pk = load_run(tmp_path / "r").packets
    got = pk[pk.cause == "received"]
    # a 30-byte beacon is 36 bytes on air: 1.152 ms at 250 kbit/s (it was 0.96 ms, 17 % short)
    assert len(got) and ((got.t_rx_s - got.t_tx_s) - (30 + 6) * 8 / 250e3).abs().max() < 1e-12
    assert (pk[pk.kind == "beacon"].bytes_on_air == 36).all()


@pytest.mark.parametrize("known, on_air", [(3, 30 + 3 * 8 + 6), (20, 30 + 20 * 8 + 11 + 2 * 6)])
def test_a_beacon_grows_with_the_jam_points_it_carries_in_frames_the_phy_allows(tmp_path, known, on_air):
    # agent 0 alone knows `known` points from the start: its beacons carry them, 8 bytes each, and
    # their airtime grows with them; what does not fit a 127-byte frame ((127 - 30) // 8 = 12 points)
    # goes on in a second frame with its own MAC header (11 bytes) and phy header (6): the others
    # learn every point
    from cosim.analysis.load import load_run
    from cosim.engines.des import DesEngine
    from cosim.runs.runner import run_experiment

    pts = [(1000.0 + 10 * k, 1000.0) for k in range(known)]

    class Told(DesEngine):
        def __init__(self, *a, **k):
            super().__init__(*a, **k)
            for x, y in pts:
                self.knowledge.add_known([0], self.knowledge.add_point(x, y, 0.0, 0), 0)

    cfg = load_config(PAPER / "fig6_cosim.toml", ['medium.channel="sinr"', "time.duration_s=3.0",
                                                  'logging.packets="all"', "medium.propagation_delay=false",
                                                  "medium.latency_s=0.0", 'medium.jitter="none"',
                                                  'sharing.mode="piggyback"', "detection.enabled=false"])
    run_experiment(cfg, tmp_path / "r", engine=Told)
    run = load_run(tmp_path / "r")
    pk, ev = run.packets, run.events
    first = pk[(pk.kind == "beacon") & (pk.src == 0)]
    assert len(first) and (first.bytes_on_air == on_air).all(), first.bytes_on_air.unique()
    got = first[first.cause == "received"]
    assert len(got) and ((got.t_rx_s - got.t_tx_s) - on_air * 8 / 250e3).abs().max() < 1e-12
    learned = ev[ev.kind == "jam_learned"]
    assert set(zip(learned.jam_x_m, learned.jam_y_m)) == set(pts)
    assert learned.agent.nunique() == cfg.n_agents - 1
    # the paper's channel models links, not frames: its beacons carry every point at their size
    paper = load_config(PAPER / "fig6_cosim.toml")
    assert paper.beacon_frames(known) == (30, 1)


def test_a_frame_that_cannot_hold_a_beacon_is_refused():
    with pytest.raises(ConfigError, match="beacon.max_bytes"):
        load_config(PAPER / "fig6_cosim.toml", ['medium.channel="sinr"', "beacon.size_bytes=200"])


@pytest.mark.parametrize("sets, needle", [
    (["jamming.areas.0.radius_m=30"], "unknown key 'jamming.areas[0].radius_m' (a rect area: allowed here: "),
    (['medium.channel="sinr"', "jammers=[{position_m=[0,0],power_dbm=0,powr=1}]"],
     "unknown key 'jammers[0].powr'; did you mean 'power_dbm'?"),
])
def test_an_unknown_key_inside_a_list_item_names_what_the_item_is_and_its_keys(sets, needle):
    with pytest.raises(ConfigError) as e:
        load_config(PAPER / "fig6_cosim.toml", sets)
    assert needle in str(e.value), str(e.value)
    if "rect" in needle:
        assert "min_m, max_m" in str(e.value)


def test_a_sweep_file_given_as_an_experiment_config_says_so():
    sweep = pathlib.Path(__file__).resolve().parents[3] / "experiments" / "sweeps" / "smoke.toml"
    with pytest.raises(ConfigError, match="is a sweep file, not an experiment config.*cosim sweep"):
        load_config(sweep)


def test_a_run_shortened_on_purpose_is_not_told_it_cannot_arrive():
    import warnings

    from cosim.config.warnings import config_warnings

    cfg = load_config(PAPER / "fig6_cosim.toml", ["time.duration_s=10"])
    assert any("cannot arrive" in w for w in config_warnings(cfg))  # the check itself still works
    assert not any("cannot arrive" in w for w in config_warnings(cfg, {"time.duration_s": "--set"}))
    with warnings.catch_warnings(record=True) as got:
        warnings.simplefilter("always")
        load_config(PAPER / "fig6_cosim.toml", ["time.duration_s=10"])
        load_config(PAPER / "fig6_cosim.toml", {"time.duration_s": 10})
    assert not any("cannot arrive" in str(w.message) for w in got)
