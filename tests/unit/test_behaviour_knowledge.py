"""A behaviour sees what an agent knows: the counterfactual test. A cheating behaviour that steers
by the jamming geometry, the jammers and the true start positions gets none of them (changing
the geometry changes nothing it does), and reading them names the way out; declared an oracle, it gets
the whole config and run.json says so."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from cosim.behaviour import AgentConfig, PaperBehaviour
from cosim.config import load_config
from cosim.runs.runner import run_experiment
from tests.conftest import PAPER


class Cheat(PaperBehaviour):
    """The paper's controller, plus a push towards whatever ground truth it can read."""

    def __init__(self, params, config):
        super().__init__(params, config)
        self.push = np.zeros(2)
        for read in (lambda c: np.mean([a.shape().bbox() for a in c.jamming.areas], axis=0)[:2],
                     lambda c: np.asarray(c.jammers[0].position_m, float),
                     lambda c: np.asarray(c.swarm.positions_m, float).mean(axis=0)):
            try:
                self.push = self.push + 0.01 * read(config)
            except (AttributeError, IndexError):
                pass

    def step(self, views):
        st = super().step(views)
        return type(st)(computed=st.computed, taken=st.taken + self.push * self.params.h_s, isolated=st.isolated,
                        f=st.f)


class OracleCheat(Cheat):
    oracle = True


def _run(tmp_path, name, behaviour, *extra):
    cfg = load_config(PAPER / "fig6_cosim.toml", [
        f'controller.behaviour="tests.unit.test_behaviour_knowledge:{behaviour}"', "time.duration_s=60.0", *extra])
    info = run_experiment(cfg, tmp_path / name)
    return info, pd.read_parquet(tmp_path / name / "agents.parquet")


# what an agent cannot know, changed where it changes nothing else: a second jamming area far
# from the swarm (no link goes near it); the jammers and the start positions cannot be changed
# without changing the radio or the run, so the last test shows they cannot be read
FAR = ('jamming.areas=[{kind="rect", min_m=[25.0, 25.0], max_m=[75.0, 75.0]}, '
       '{kind="rect", min_m=[4000.0, 4000.0], max_m=[4100.0, 4100.0]}]')


def test_changing_what_an_agent_cannot_know_changes_nothing_a_behaviour_does(tmp_path):
    _, a = _run(tmp_path, "plain", "Cheat")
    _, b = _run(tmp_path, "changed", "Cheat", FAR)
    pd.testing.assert_frame_equal(a, b, check_exact=True)


@pytest.mark.slow
def test_the_same_change_moves_an_oracle_and_run_json_lists_it(tmp_path):
    info_a, a = _run(tmp_path, "plain", "OracleCheat")
    info_b, b = _run(tmp_path, "changed", "OracleCheat", FAR)
    assert not np.allclose(a[["x_m", "y_m"]].to_numpy(), b[["x_m", "y_m"]].to_numpy())
    assert any("oracle = True" in o for o in info_a["oracles"])
    info_c, _ = _run(tmp_path, "honest", "Cheat")
    assert not any("controller.behaviour" in o for o in info_c["oracles"])


def test_reading_the_ground_truth_names_the_way_out():
    cfg = load_config(PAPER / "fig6_cosim.toml")
    view = AgentConfig(cfg)
    assert view.controller is cfg.controller and view.n_agents == 7 and view.destination is cfg.destination
    for name in ("jamming", "jammers", "swarm", "seed", "medium"):
        with pytest.raises(AttributeError, match="oracle = True"):
            getattr(view, name)
    with pytest.raises(AttributeError):
        view.controller = None
