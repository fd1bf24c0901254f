"""The seeded start formations, and the config key that uses them."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from cosim.config import ConfigError, config_to_dict, parse_config
from cosim.models.formation import formation


def test_hex_lattice_has_every_nearest_neighbour_at_the_spacing():
    for n in (7, 20, 200):
        q = formation("hex", n, 32.07)
        assert q.shape == (n, 2)
        d, _ = cKDTree(q).query(q, k=2)
        assert np.allclose(d[:, 1], 32.07)
    assert np.allclose(formation("hex", 7, 10.0)[0], 0.0)  # the centre first
    assert np.allclose(np.hypot(*formation("hex", 7, 10.0)[1:].T), 10.0)  # then the first ring


def test_disc_and_line_and_seeds():
    a = formation("disc", 500, 30.0, center_m=(5, 5), radius_m=100.0, seed=2)
    assert (np.hypot(*(a - 5).T) <= 100.0).all() and abs(np.hypot(*(a - 5).T).mean() - 200 / 3) < 5
    assert np.array_equal(a, formation("disc", 500, 30.0, center_m=(5, 5), radius_m=100.0, seed=2))
    assert not np.array_equal(a, formation("disc", 500, 30.0, center_m=(5, 5), radius_m=100.0, seed=3))
    line = formation("line", 4, 10.0, heading_deg=90.0)
    assert np.allclose(line, [[0, -15], [0, -5], [0, 5], [0, 15]])
    j = formation("hex", 20, 30.0, jitter_m=2.0, seed=1)
    assert 0 < np.abs(j - formation("hex", 20, 30.0)).max() <= 2.0


def test_the_config_builds_positions_from_a_formation_and_keeps_them():
    base = {"name": "f", "destination": {"position_m": [0, 0]}}
    cfg = parse_config({**base, "swarm": {"formation": {"kind": "hex", "n": 19, "spacing_m": 20.0}}})
    assert cfg.n_agents == 19
    again = parse_config(config_to_dict(cfg))  # run.json's config reads back the same
    assert again.swarm.positions_m == cfg.swarm.positions_m
    with pytest.raises(ConfigError, match="give formation or positions_m, not both"):
        parse_config({**base, "swarm": {"formation": {"kind": "hex", "n": 3}, "positions_m": [[0, 0], [1, 1], [2, 2]]}})
    with pytest.raises(ConfigError, match="swarm.formation.kind"):
        parse_config({**base, "swarm": {"formation": {"kind": "grid", "n": 3}}})
