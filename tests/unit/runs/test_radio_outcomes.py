"""Outcomes on the shared channel know the radio: the jammer's denied region and a lost agent
from the link budget, computed here from the config's numbers (not from cosim's radio code)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from cosim.config import load_config
from cosim.runs.outcomes import in_denied_region, radio_lost
from tests.conftest import ROOT

CFG = ROOT / "experiments" / "radio" / "fig6_sinr.toml"


def _by_hand(cfg):
    """(the denied radius around the constant jammer, the decodable reach without it) from the
    log-distance budget PL = PL0 + 10 n log10(d / d0), noise -174 + 10 log10(B) + NF, a neighbour
    at r*, and the admission SINR c / -ln(P_T) with c = beta SNR(r0)."""
    s, ch, jc = cfg.medium.sinr, cfg.channel, cfg.jammers[0]

    def rx(d, tx=s.tx_power_dbm):
        return tx - s.reference_loss_db - 10 * s.path_loss_exponent * math.log10(d / s.reference_distance_m)

    mw = lambda dbm: 10 ** (dbm / 10)  # noqa: E731
    noise = mw(-174 + 10 * math.log10(s.bandwidth_hz) + s.noise_figure_db)
    c = ch.params().beta * mw(rx(ch.params().r0_m)) / noise
    thr = c / -math.log(ch.reception_threshold)
    from cosim.models.channel import optimal_distance

    jam_needed = mw(rx(optimal_distance(ch.params()))) / thr - noise  # J at which S(r*) / (N + J) = thr
    d_jam = s.reference_distance_m * 10 ** ((jc.power_dbm - s.reference_loss_db - 10 * math.log10(jam_needed))
                                            / (10 * s.path_loss_exponent))
    d_reach = s.reference_distance_m * 10 ** ((s.tx_power_dbm - s.reference_loss_db - 10 * math.log10(thr * noise))
                                              / (10 * s.path_loss_exponent))
    return d_jam, d_reach


def test_a_detection_is_inside_the_jammers_denied_region_within_its_radius():
    cfg = load_config(CFG)
    d_jam, _ = _by_hand(cfg)
    jx, jy = cfg.jammers[0].position_m
    pts = np.array([[jx + 0.99 * d_jam, jy], [jx + 1.01 * d_jam, jy], [jx, jy - 0.5 * d_jam], [jx + 3 * d_jam, jy]])
    got = in_denied_region(cfg, pts, np.zeros(4), np.zeros(4))
    assert got.tolist() == [True, False, True, False]
    # high above it: the 3-D distance counts
    assert not in_denied_region(cfg, pts[:1], np.zeros(1), np.array([2 * d_jam]))[0]


def test_an_agent_is_lost_when_no_other_is_within_decodable_reach_under_the_jamming(tmp_path):
    cfg = load_config(CFG)
    d_jam, d_reach = _by_hand(cfg)
    jx, jy = cfg.jammers[0].position_m
    far = jx + 50 * d_jam
    rows = [  # at the last sample: a pair far from the jammer, 0.9 x the reach apart (linked);
        # one beside the jammer with a partner 20 m away (jammed: lost); one alone far away (lost)
        (far, jy), (far + 0.9 * d_reach, jy), (jx + 1.0, jy), (jx + 21.0, jy), (far, jy + 10 * d_reach)]
    a = pd.DataFrame({"t_s": 10.0, "agent": np.arange(len(rows)), "x_m": [r[0] for r in rows],
                      "y_m": [r[1] for r in rows], "z_m": 0.0})
    a.to_parquet(tmp_path / "agents.parquet")
    lost = sorted(radio_lost(cfg, tmp_path).tolist())
    # by hand: agent 3 hears agent 2 (20 m) under the jammer's power 21 m away?
    sv, jc = cfg.medium.sinr, cfg.jammers[0]
    mw = lambda dbm: 10 ** (dbm / 10)  # noqa: E731
    rx = lambda d, tx: tx - sv.reference_loss_db - 10 * sv.path_loss_exponent * math.log10(d)  # noqa: E731
    noise = mw(-174 + 10 * math.log10(sv.bandwidth_hz) + sv.noise_figure_db)
    snr_reach = mw(rx(d_reach, sv.tx_power_dbm)) / noise  # the admission SINR (the reach's SNR)
    hears = mw(rx(20.0, sv.tx_power_dbm)) / (noise + mw(rx(21.0, jc.power_dbm))) >= snr_reach * (1 - 1e-9)
    assert lost == ([2, 4] if hears else [2, 3, 4])
    assert hears  # (20 m is inside the 29 m denied radius of r* = 32 m, yet agent 2 is near enough)
