"""The built-in sharing rules written as protocols (cosim.protocols.sharing, with
``sharing.mode = "none"``) give the files of the built-in rules: bit for bit for piggyback and
flood, on the paper's channel and on the shared channel; the oracle's trajectories and metrics
bit for bit, its events but for the hops column (see the module's docstring).

A file's digest is the one tools/fixed_seed_digest.py takes (the Arrow stream without metadata).
"""

from __future__ import annotations

import hashlib
import json

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from cosim.config import load_config
from cosim.runs.runner import run_experiment
from tests.conftest import PAPER, ROOT

RADIO = ROOT / "experiments" / "radio"
TABLES = ("agents.parquet", "events.parquet", "metrics.parquet", "packets.parquet")


def _digest(path, drop=()) -> str:
    t = pq.read_table(path)
    t = t.drop_columns([c for c in drop if c in t.column_names])
    t = t.cast(pa.schema([pa.field(f.name, f.type, f.nullable) for f in t.schema]))
    sink = pa.BufferOutputStream()
    with pa.ipc.new_stream(sink, t.schema) as w:
        w.write_table(t)
    return hashlib.sha256(sink.getvalue().to_pybytes()).hexdigest()


def _both(tmp_path, path, overrides, mode):
    name = {"piggyback": "Piggyback", "flood": "Flood", "oracle": "Oracle"}[mode]
    a, b = tmp_path / "builtin", tmp_path / "protocol"
    run_experiment(load_config(path, overrides + [f'sharing.mode="{mode}"']), a)
    run_experiment(load_config(path, overrides + ['sharing.mode="none"',
                                                  f'protocols=["cosim.protocols.sharing:{name}"]']), b)
    return a, b


def _counts(folder):
    info = json.loads((folder / "run.json").read_text())
    return {k: info.get(k) for k in ("packet_counts", "event_counts", "final", "sim_time_s")}


CASES = {
    # jam points spread on beacons (the swarm meets the area from about 38 s; flood at 70 s is the
    # quick test below)
    "fig6_cosim_piggyback": (PAPER / "fig6_cosim.toml", ["time.duration_s=110.0"], "piggyback"),
    "fig6_cosim_flood_zero_phase": (PAPER / "fig6_cosim.toml", [
        "seed=2", 'beacon.phase="zero"', 'medium.jitter="none"', "time.duration_s=100.0"], "flood"),
    # the shared channel: beacons that grow with their points, the channel resolved before a
    # beacon only when a waiting one carries reports, as the built-in does
    "fig6_sinr_piggyback": (RADIO / "fig6_sinr.toml", ["time.duration_s=80.0"], "piggyback"),
    "jammer_reactive_flood_prr": (RADIO / "jammer_reactive.toml", [
        "time.duration_s=60.0", 'receiver.quality="prr"', 'medium.sinr.fading="rayleigh"',
        "medium.sinr.shadowing_sigma_db=4.0", 'beacon.timing="poisson"'], "flood"),
}


@pytest.mark.slow
@pytest.mark.parametrize("case", sorted(CASES))
def test_a_sharing_rule_as_a_protocol_gives_the_builtin_files_bit_for_bit(tmp_path, case):
    path, overrides, mode = CASES[case]
    a, b = _both(tmp_path, path, overrides, mode)
    for name in TABLES:
        assert _digest(a / name) == _digest(b / name), f"{case}: {name} differs"
    assert _counts(a) == _counts(b)
    learned = json.loads((a / "run.json").read_text())["event_counts"].get("jam_learned", 0)
    assert learned > 0, "the case shares nothing: it would not test the rule"


def test_flood_as_a_protocol_quick(tmp_path):
    """A short flood case for the quick suite: reports sent, relayed and learned, identical files."""
    a, b = _both(tmp_path, PAPER / "fig6_cosim.toml", ["seed=4", "time.duration_s=70.0"], "flood")
    for name in TABLES:
        assert _digest(a / name) == _digest(b / name), name
    assert _counts(a)["event_counts"].get("jam_learned", 0) > 0


@pytest.mark.slow
def test_the_oracle_as_a_protocol_flies_the_same_and_differs_only_in_hops(tmp_path):
    a, b = _both(tmp_path, PAPER / "fig6_cosim.toml", [
        "seed=5", "jamming.areas.0.active_s=[0.0, 90.0]", "time.duration_s=120.0"], "oracle")
    for name in ("agents.parquet", "metrics.parquet", "packets.parquet"):
        assert _digest(a / name) == _digest(b / name), name
    assert _digest(a / "events.parquet", drop=["hops"]) == _digest(b / "events.parquet", drop=["hops"])
    ea, eb = pq.read_table(a / "events.parquet").to_pandas(), pq.read_table(b / "events.parquet").to_pandas()
    learned_a, learned_b = ea[ea.kind == "jam_learned"], eb[eb.kind == "jam_learned"]
    assert len(learned_a) > 0
    assert learned_a.hops.isna().all() and (learned_b.hops == 1).all()


@pytest.mark.slow
def test_a_wrong_rule_is_caught(tmp_path):
    """The power of the comparison: a piggyback protocol that forgets to add its hop gives other
    events (the hops of what is learned)."""
    from cosim.plugins import trusted

    (tmp_path / "wrong_piggyback.py").write_text(
        "from cosim.protocols.sharing import Piggyback\n"
        "class Wrong(Piggyback):\n"
        "    def on_beacon(self, beacon):\n"
        "        for r in beacon.fields.get('reports', ()):\n"
        "            self.provider.learn_jam_report(r, beacon.src, r.hops, t_s=beacon.t_received)\n")
    over = ["time.duration_s=70.0"]
    a = tmp_path / "a"
    run_experiment(load_config(PAPER / "fig6_cosim.toml", over), a)
    with trusted([tmp_path]):
        b = tmp_path / "b"
        run_experiment(load_config(PAPER / "fig6_cosim.toml", over + [
            'sharing.mode="none"', 'protocols=["wrong_piggyback:Wrong"]']), b)
    assert _digest(a / "events.parquet") != _digest(b / "events.parquet")


def _isolation_pair(tmp_path, path, overrides):
    a, b = tmp_path / "builtin", tmp_path / "protocol"
    run_experiment(load_config(path, overrides), a)
    run_experiment(load_config(path, overrides + ['protocols=["cosim.protocols.detectors:Isolation"]']), b)
    return a, b


def test_the_isolation_test_as_a_detector_protocol_gives_the_builtin_files(tmp_path):
    """The paper's isolation test through the interface (on_tick, neighbours' phi, set_jammed)."""
    a, b = _isolation_pair(tmp_path, PAPER / "fig6_cosim.toml", ["time.duration_s=70.0"])
    for name in TABLES:
        assert _digest(a / name) == _digest(b / name), name
    assert _counts(a)["event_counts"].get("jam_detected", 0) > 0


@pytest.mark.slow
def test_the_isolation_detector_protocol_on_the_shared_channel_with_a_decaying_prr(tmp_path):
    a, b = _isolation_pair(tmp_path, RADIO / "fig6_sinr.toml", ["time.duration_s=70.0", 'receiver.quality="prr"'])
    for name in TABLES:
        assert _digest(a / name) == _digest(b / name), name
    assert _counts(a)["event_counts"].get("jam_detected", 0) > 0


def test_a_wrong_isolation_test_is_caught(tmp_path):
    """Its power: jammed on fewer than two good links (not on none) gives other files. (A threshold
    0.02 above P_T, or the quality in place of phi, give the same 70 s: in the paper's jamming area
    every link drops far below P_T at once.)"""
    from cosim.plugins import trusted

    (tmp_path / "wrong_isolation.py").write_text(
        "from cosim.protocols.detectors import Isolation\n"
        "class WrongIso(Isolation):\n"
        "    def on_tick(self):\n"
        "        pv = self.provider\n"
        "        pv.set_jammed(sum(n.phi >= pv.link_threshold for n in pv.neighbours()) < 2)\n")
    a = tmp_path / "a"
    over = ["time.duration_s=70.0"]
    run_experiment(load_config(PAPER / "fig6_cosim.toml", over), a)
    with trusted([tmp_path]):
        b = tmp_path / "b"
        run_experiment(load_config(PAPER / "fig6_cosim.toml", over + ['protocols=["wrong_isolation:WrongIso"]']), b)
    assert _digest(a / "events.parquet") != _digest(b / "events.parquet")
