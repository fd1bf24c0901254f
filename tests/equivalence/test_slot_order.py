"""Two ways of doing the same thing that must leave the same files: the tables' slots renumbered
as the swarm moves (``Medium._keep_slots_in_order``) or not, and the piggyback reader's test of a
beacon's carried points one by one or in one numpy call (``Piggyback.FEW``)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from cosim.engines.des.linkstore import LinkStore
from cosim.engines.des.radio.medium import Medium
from cosim.engines.des.tables import NeighbourTables
from cosim.runs.bench import POINT, workload_config
from cosim.runs.runner import run_experiment

FILES = ("agents", "events", "packets")


def _config():
    # 100 agents spreading jam points on beacons, every packet logged
    return workload_config("swarm", 100, 12.0, sets=POINT + ('logging.packets="all"',))


def _run(tmp_path, name, monkeypatch, reorder_at):
    """The run, the sizes of its renumberings and, after each rebuild, the fraction of
    consecutive candidate links not in consecutive slots."""
    calls, disorder = [], []
    renumber, keep = LinkStore.reorder, Medium._keep_slots_in_order

    def counted(self, first):
        calls.append(len(first))
        return renumber(self, first)

    def watched(self):
        keep(self)
        disorder.append(np.count_nonzero(np.diff(self.cand_slot) != 1) / (len(self.cand_slot) - 1))

    monkeypatch.setattr(LinkStore, "reorder", counted)
    monkeypatch.setattr(Medium, "_keep_slots_in_order", watched)
    if reorder_at is not None:
        monkeypatch.setattr(Medium, "REORDER_AT", reorder_at)
    info = run_experiment(_config(), tmp_path / name)
    monkeypatch.setattr(LinkStore, "reorder", renumber)
    monkeypatch.setattr(Medium, "_keep_slots_in_order", keep)
    return info, calls, disorder


def _frames(folder):
    return {name: pd.read_parquet(folder / f"{name}.parquet") for name in FILES}


@pytest.fixture(scope="module")
def never(tmp_path_factory):
    mp = pytest.MonkeyPatch()
    try:
        tmp = tmp_path_factory.mktemp("never")
        info, calls, disorder = _run(tmp, "run", mp, 2.0)  # more than every link out of order: never
    finally:
        mp.undo()
    assert calls == [] and info["status"] == "complete"
    return info, _frames(tmp / "run"), disorder


@pytest.mark.slow
def test_renumbering_at_every_rebuild_gives_the_files_of_never(never, tmp_path, monkeypatch):
    info, calls, _ = _run(tmp_path, "always", monkeypatch, 0.0)  # every rebuild that finds disorder
    assert len(calls) > 20 and min(calls) > 500  # it did renumber, many times, many links
    ref_info, ref, _ = never
    for key in ("packet_counts", "event_counts", "final", "radio_counts"):
        assert info[key] == ref_info[key], key
    assert info["event_counts"]["jam_learned"] > 100  # jam points travelled on the beacons
    got = _frames(tmp_path / "always")
    for name in FILES:
        pd.testing.assert_frame_equal(got[name], ref[name], check_exact=True)


@pytest.mark.slow
def test_a_renumbering_that_forgets_the_unread_links_changes_the_files(never, tmp_path, monkeypatch):
    """The comparison's power: the tables' lists of links not yet read left in the old numbers."""

    def forgetful(self, new_of_old):
        self._kslots = {k: new_of_old[v] for k, v in self._kslots.items()}

    monkeypatch.setattr(NeighbourTables, "_renumber", forgetful)
    info, calls, _ = _run(tmp_path, "forgetful", monkeypatch, 0.0)
    assert len(calls) > 20
    got = _frames(tmp_path / "forgetful")
    assert any(not got[name].equals(never[1][name]) for name in FILES)


@pytest.mark.slow
def test_the_default_keeps_a_senders_links_in_consecutive_slots(never, tmp_path, monkeypatch):
    """As the swarm moves, new links take new slots and a sender's links scatter (more than half
    of the consecutive ones in 12 s here); the default renumbering keeps the fraction under its
    bound, renumbering a few times, and the files stay those of never renumbering."""
    assert len(never[2]) > 100 and max(never[2]) > 2 * Medium.REORDER_AT
    info, calls, disorder = _run(tmp_path, "default", monkeypatch, None)
    assert 0 < len(calls) < len(disorder) / 10 and max(disorder) <= Medium.REORDER_AT
    got = _frames(tmp_path / "default")
    for name in FILES:
        pd.testing.assert_frame_equal(got[name], never[1][name], check_exact=True)


@pytest.mark.parametrize("few", [0, pytest.param(10**9, marks=pytest.mark.slow)])  # the other in the full suite
def test_carried_points_tested_one_by_one_or_at_once_give_the_same_files(few, never, tmp_path, monkeypatch):
    """The piggyback reader tests a beacon's carried points against what the receiver knows one
    by one (a few) or in one numpy call (more): either way for every beacon, the same files."""
    from cosim.engines.des.sharing import Piggyback

    monkeypatch.setattr(Piggyback, "FEW", few)
    info, _, _ = _run(tmp_path, "few", monkeypatch, 2.0)
    got = _frames(tmp_path / "few")
    assert info["event_counts"] == never[0]["event_counts"]
    for name in FILES:
        pd.testing.assert_frame_equal(got[name], never[1][name], check_exact=True)
