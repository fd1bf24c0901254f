"""Protocols of your own (cosim.Protocol, docs/protocols.md): messages through the radio, timers,
what an agent knows, jam points handed to the controller, protocol.parquet.

Expectations come from what each test sets up (who is in reach, when timers are due, what was
sent), not from the engine's own log."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parents[4]
FIG6_COSIM = ROOT / "experiments/paper/fig6_cosim.toml"
FIG6_SINR = ROOT / "experiments/radio/fig6_sinr.toml"
DOC = ROOT / "docs/protocols.md"


def _module(folder: Path, name: str, code: str) -> None:
    (folder / f"{name}.py").write_text(textwrap.dedent(code))


STILL_BEHAVIOUR = """
    from cosim.behaviour import PaperBehaviour
    from cosim.models.step import Step

    class Still(PaperBehaviour):
        def step(self, views):
            st = super().step(views)
            return Step(computed=st.computed, taken=st.taken * 0.0, isolated=st.isolated * False, f=st.f)
"""


def _run(tmp_path, config, overrides, name="run"):
    import cosim
    from cosim.plugins import trusted

    _module(tmp_path, "still_behaviour", STILL_BEHAVIOUR)
    with trusted([tmp_path]):
        return cosim.run(config, tmp_path / name, overrides=overrides)


#: a still swarm of 5, every pair 10 m apart or less, on the ideal channel: every frame reaches all
STILL = {"swarm.positions_m": [[0, 0], [10, 0], [0, 10], [10, 10], [5, 5]], "medium.channel": "ideal",
         "controller.behaviour": "still_behaviour:Still", "jamming.areas": [], "time.duration_s": 10.0,
         "destination.position_m": [500, 500]}


@pytest.mark.slow  # (real processes or a full tmpfs: CI runs it; the quick suite skips it)
def test_the_docs_example_runs_with_the_installed_command_from_the_current_folder(tmp_path):
    """The worked example from docs/protocols.md, saved in the folder the command runs from."""
    exe = shutil.which("cosim")
    if exe is None:
        pytest.fail("the cosim console script is not installed: pip install -e '.[test]'")
    blocks = re.findall(r"```python\n(.*?)```", DOC.read_text(), re.S)
    (tmp_path / "my_protocols.py").write_text(blocks[0])
    r = subprocess.run([exe, "run", str(FIG6_COSIM), "--set", 'protocols=["my_protocols:Counter"]', "--set",
                        "time.duration_s=5", "--no-plot", "--no-baseline", "--out", str(tmp_path / "r")],
                       capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    t = pd.read_parquet(tmp_path / "r" / "protocol.parquet")
    assert set(t.columns) == {"t_s", "agent", "protocol", "from_agent", "beacons", "hellos", "neighbours"}
    assert (t.protocol == "Counter").all() and t.hellos.max() > 0 and t.neighbours.max() > 0
    pk = pd.read_parquet(tmp_path / "r" / "packets.parquet")
    assert (pk.kind == "message").sum() > 0
    # the counts it wrote at the end are the beacons its receiver admitted, pair by pair
    counted = t.dropna(subset=["beacons"]).set_index(["agent", "from_agent"]).beacons.astype(int)
    admitted = pk[(pk.kind == "beacon") & pk.admitted].groupby(["dst", "src"]).size()
    admitted.index.names = ["agent", "from_agent"]
    assert counted.sort_index().to_dict() == admitted.sort_index().to_dict()
    # and the Python block, in the same folder
    (tmp_path / "experiments").symlink_to(ROOT / "experiments")
    r = subprocess.run([sys.executable, "-c", blocks[1].replace('"time.duration_s": 30', '"time.duration_s": 5')],
                       capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "from_agent" in r.stdout


HELLO = """
    import cosim

    class Hello(cosim.Protocol):
        columns = {"heard": "int64", "from_agent": "int64", "t_sent": "float64", "size": "int64"}

        def start(self):
            self.provider.schedule(1.0 + 0.1 * self.agent, "hello")

        def on_timer(self, name):
            self.provider.send(("hello", self.agent), size_bytes=20 + self.agent)
            self.provider.schedule(2.0, "hello")

        def on_message(self, msg):
            assert msg.payload == ("hello", msg.src)
            self.provider.log(heard=1, from_agent=msg.src, t_sent=msg.t_sent, size=msg.size_bytes)
"""


def test_every_broadcast_reaches_every_agent_in_reach_once_at_its_timers(tmp_path):
    """Agent i says hello at 1 + 0.1 i, then every 2 s, to 4 others all in reach: each receiver's
    rows are exactly the hellos the others sent before the end."""
    _module(tmp_path, "hello_mod", HELLO)
    run = _run(tmp_path, FIG6_COSIM, {**STILL, "protocols": ["hello_mod:Hello"]})
    t = run.protocol
    end = 10.0
    expected = []
    for src in range(5):
        s = 1.0 + 0.1 * src
        while s <= end:
            expected += [(dst, src, round(s, 9)) for dst in range(5) if dst != src]
            s += 2.0
    got = sorted(zip(t.agent.tolist(), t.from_agent.tolist(), t.t_sent.round(9).tolist()))
    assert got == sorted(expected)
    assert (t["size"] == 20 + t.from_agent).all()
    assert np.allclose(t.t_s, t.t_sent)  # the ideal channel: no delay
    pk = run.packets[run.packets.kind == "message"]
    from cosim.config import parse_config

    overhead = parse_config(run.config).medium.overhead_bytes
    assert len(pk) == len(expected) and (pk.bytes_on_air == 20 + pk.src + overhead).all()


def test_a_message_takes_its_airtime_and_a_unicast_reaches_only_its_addressee(tmp_path):
    """On the shared channel a message of b bytes is (b + 6) x 8 / 250 kbit/s on air; a unicast is
    handed only to its addressee; a cancelled timer never fires."""
    _module(tmp_path, "uni", """
        import cosim

        class Uni(cosim.Protocol):
            columns = {"src": "int64", "delay": "float64", "fired": "string"}

            def start(self):
                if self.agent == 0:
                    self.provider.schedule(0.5, "talk")
                    self.provider.cancel(self.provider.schedule(0.7, "never"))

            def on_timer(self, name):
                self.provider.log(fired=name)
                self.provider.send("to 2", size_bytes=100, dst=2)

            def on_message(self, msg):
                self.provider.log(src=msg.src, delay=msg.t_received - msg.t_sent)
    """)
    over = {**STILL, "medium.channel": "sinr", "jammers": [], "protocols": ["uni:Uni"], "time.duration_s": 2.0}
    run = _run(tmp_path, FIG6_SINR, over)
    t = run.protocol
    assert t.fired.dropna().tolist() == ["talk"]
    got = t.dropna(subset=["src"])
    assert got.agent.tolist() == [2] and got.src.tolist() == [0]
    air = (100 + 6) * 8 / 250_000
    assert air <= float(got.delay.iloc[0]) < air + 0.02  # its airtime, and the MAC's backoff at most
    pk = run.packets[run.packets.kind == "message"]
    assert (pk.bytes_on_air == 106).all() and pk.delivered.sum() >= 1  # heard by the others too


def test_a_protocol_hands_the_controller_a_jam_point_and_sees_it_known(tmp_path):
    _module(tmp_path, "tell", """
        import cosim

        class Tell(cosim.Protocol):
            columns = {"known": "int64", "new": "bool"}

            def start(self):
                if self.agent == 0:
                    self.provider.schedule(1.0, "tell")

            def on_timer(self, name):
                new = self.provider.learn_jam_point(40.0, 40.0, source=3)
                again = self.provider.learn_jam_point(40.0, 40.0, source=3)
                self.provider.log(known=len(self.provider.known_jam_points()), new=new and not again)
    """)
    run = _run(tmp_path, FIG6_COSIM, {**STILL, "protocols": ["tell:Tell"], "time.duration_s": 3.0})
    row = run.protocol.iloc[0]
    assert row.known == 1 and bool(row.new)
    ev = run.events[run.events.kind == "jam_learned"].sort_values("t_s")
    first = ev.iloc[0]
    assert first.agent == 0 and first.peer == 3 and first.t_s == 1.0
    assert float(first.jam_x_m) == 40.0 and float(first.jam_y_m) == 40.0
    # then it is agent 0's like any point it knows: its beacons carry it to the others (piggyback)
    assert sorted(ev.agent.tolist()) == [0, 1, 2, 3, 4] and (ev.iloc[1:].peer != 3).any()
    assert (ev.iloc[1:].t_s > 1.0).all()
    known = run.agents.set_index(["t_s", "agent"]).known_jams
    assert known[(0.0, 0)] == 0 and known[(3.0, 0)] == 1


def test_bad_protocols_are_one_line(tmp_path, capsys):
    from tests.conftest import cosim_in_process

    _module(tmp_path, "notone", "class NotAProtocol:\n    pass\n")
    r = cosim_in_process("run", FIG6_COSIM, "--set", 'protocols=["notone:NotAProtocol"]', "--no-plot",
                         "--out", tmp_path / "r", cwd=tmp_path)
    assert r.returncode == 2 and "not a subclass of cosim.Protocol" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "r").exists()
    r = cosim_in_process("validate", ROOT / "experiments/paper/fig6.toml", "--set", 'protocols=["notone:X"]',
                         cwd=tmp_path)
    assert r.returncode == 2 and "protocols run on engine = \"des\"" in r.stderr
    _module(tmp_path, "cols", "import cosim\nclass C(cosim.Protocol):\n    columns = {'x': 'float32'}\n")
    r = cosim_in_process("run", FIG6_COSIM, "--set", 'protocols=["cols:C"]', "--no-plot", "--out", tmp_path / "c",
                         cwd=tmp_path)
    assert r.returncode == 2 and "float32" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_a_run_without_protocols_writes_no_protocol_table(tmp_path):
    run = _run(tmp_path, FIG6_COSIM, {**STILL, "time.duration_s": 1.0})
    assert not (Path(run.path) / "protocol.parquet").exists()
    assert "protocol.parquet" not in json.loads((Path(run.path) / "run.json").read_text())["files"]


GOSSIP = """
    import cosim

    class Gossip(cosim.Protocol):
        columns = {"src": "int64", "value": "int64", "t_sent": "float64"}
        beacon_bytes = BYTES

        def start(self):
            self.n = 0

        def beacon_fields(self):
            self.n += 1
            return {"count": self.n, "me": self.agent}

        def on_beacon(self, b):
            assert b.fields["me"] == b.src
            self.provider.log(src=b.src, value=b.fields["count"], t_sent=b.t_sent)
"""


def test_beacon_fields_reach_every_receiver_of_that_beacon(tmp_path):
    """Each sender's k-th beacon carries k; on the ideal channel every other agent hears each one:
    receiver r's rows from sender j are 1, 2, ... K_j at j's beacon times, K_j = the beacons j sent."""
    _module(tmp_path, "gossip", GOSSIP.replace("BYTES", "0"))
    run = _run(tmp_path, FIG6_COSIM, {**STILL, "protocols": ["gossip:Gossip"], "time.duration_s": 3.0})
    t = run.protocol
    sent = run.packets[run.packets.kind == "beacon"].groupby("src").t_tx_s.unique()
    for (_r, j), rows in t.groupby(["agent", "src"]):
        times = np.sort(sent[j])
        assert rows.value.tolist() == list(range(1, len(times) + 1)) and np.allclose(rows.t_sent, times)
    assert len(t) == 5 * 4 * len(sent[0]) and set(t.agent) == set(range(5))


@pytest.mark.slow
def test_a_protocol_that_only_listens_changes_no_trajectory(tmp_path):
    """With beacon_bytes = 0 the beacons go one event each (a window cannot wait for a protocol) and
    every file of the run is the one it is without the protocol."""
    _module(tmp_path, "gossip", GOSSIP.replace("BYTES", "0"))
    over = {"time.duration_s": 60.0, "seed": 3}
    plain = _run(tmp_path, FIG6_COSIM, over, name="plain")
    heard = _run(tmp_path, FIG6_COSIM, {**over, "protocols": ["gossip:Gossip"]}, name="heard")
    pd.testing.assert_frame_equal(plain.agents, heard.agents)
    pd.testing.assert_frame_equal(plain.events, heard.events)
    pd.testing.assert_frame_equal(plain.packets, heard.packets)
    assert len(heard.protocol) == int(heard.packets.query("kind == 'beacon'").admitted.sum())


def test_beacon_bytes_make_the_beacon_longer_on_air(tmp_path):
    _module(tmp_path, "gossip", GOSSIP.replace("BYTES", "12"))
    over = {**STILL, "medium.channel": "sinr", "jammers": [], "protocols": ["gossip:Gossip"], "time.duration_s": 2.0}
    run = _run(tmp_path, FIG6_SINR, over)
    b = run.packets[run.packets.kind == "beacon"]
    from cosim.config import load_config

    size = load_config(FIG6_SINR).beacon.size_bytes
    assert (b.bytes_on_air == size + 12 + 6).all()  # (and the phy's 6-byte header)
    assert len(run.protocol) == int(b.admitted.sum())


SEQS = """
    import cosim

    class Seqs(cosim.Protocol):
        columns = {"src": "int64", "seq": "int64", "rssi_dbm": "float64", "t_rx": "float64",
                   "lag_s": "float64"}

        def on_beacon(self, b):
            self.provider.log(src=b.src, seq=b.seq, rssi_dbm=b.rssi_dbm, t_rx=b.t_received,
                              lag_s=self.provider.now - b.t_received)
"""


def test_a_beacon_carries_its_number_and_is_handed_up_in_order_by_the_next_tick(tmp_path):
    """On the ideal channel every beacon arrives: each sender's numbers are 0, 1, 2, ... at every
    receiver, in arrival order, and a beacon is handed up no later than the next control tick."""
    _module(tmp_path, "seqs", SEQS)
    run = _run(tmp_path, FIG6_COSIM, {**STILL, "protocols": ["seqs:Seqs"], "time.duration_s": 5.0})
    t = run.protocol
    h = float(run.config["time"]["control_period_s"])
    for (_r, _j), rows in t.groupby(["agent", "src"]):
        assert rows.seq.tolist() == list(range(len(rows)))
    for _r, rows in t.groupby("agent"):
        assert (np.diff(rows.t_rx.to_numpy()) >= 0).all()  # arrival order
    assert (t.lag_s >= 0).all() and (t.lag_s <= h + 1e-9).all()
    assert t.rssi_dbm.isna().all()  # (no radio measures dBm on the links)


def test_a_beacon_carries_the_power_it_arrived_with_on_the_shared_channel(tmp_path):
    """Two still agents 20 m apart, no fading or shadowing: the RSSI is the link budget's mean
    power at 20 m (cosim.models.radio, from the config's radio), every beacon."""
    from cosim.config import parse_config
    from cosim.models.radio import mean_rx_dbm, params_from_config

    _module(tmp_path, "seqs", SEQS)
    over = {**STILL, "swarm.positions_m": [[0, 0], [20, 0]], "medium.channel": "sinr", "jammers": [],
            "protocols": ["seqs:Seqs"], "time.duration_s": 5.0}
    run = _run(tmp_path, FIG6_SINR, over)
    cfg = parse_config(run.config)
    assert cfg.medium.sinr.fading == "none" and cfg.medium.sinr.shadowing_sigma_db == 0
    want = float(mean_rx_dbm(20.0, params_from_config(cfg.medium.sinr)))
    t = run.protocol
    assert len(t) > 40 and np.allclose(t.rssi_dbm, want, atol=1e-9)


DISTANCES = """
    import cosim

    class Distances(cosim.Protocol):
        columns = {"src": "int64", "d_m": "float64", "when": "string"}

        def start(self):
            self.provider.schedule(1.05, "look")

        def on_timer(self, name):
            for nb in self.provider.neighbours():
                self.provider.log(src=nb.id, d_m=nb.distance_m, when="timer")

        def on_tick(self):
            for nb in self.provider.neighbours():
                self.provider.log(src=nb.id, d_m=nb.distance_m, when="tick")
"""


def test_a_neighbours_distance_is_in_three_dimensions_at_a_tick_and_outside_one(tmp_path):
    """Two still agents 20 m apart horizontally, 15 m apart in altitude: every neighbour entry is
    25 m away, whether read at a control tick or from a timer."""
    _module(tmp_path, "distances", DISTANCES)
    over = {**STILL, "swarm.positions_m": [[0, 0], [20, 0]], "swarm.altitude_m": [0.0, 15.0],
            "protocols": ["distances:Distances"], "time.duration_s": 3.0}
    t = _run(tmp_path, FIG6_COSIM, over).protocol
    assert set(t["when"]) == {"timer", "tick"}
    assert np.allclose(t.d_m, 25.0)
