"""The shared-channel radio's config sections: ``[medium.sinr]``, ``[medium.csma]`` and ``[[jammers]]``.

Used only with ``medium.channel = "sinr"`` (docs/radio.md); the paper's channel ignores them.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from cosim.config.base import Pair, Point, _Section

__all__ = ["SinrConfig", "CsmaConfig", "JammerConfig", "CAUSES", "MODULATIONS"]

#: what happened to a packet at a candidate receiver (packets.parquet ``cause``)
CAUSES = ("received", "lost", "below_sensitivity", "sinr", "half_duplex", "dropped_busy", "dropped_queue",
          "receiver_busy")
MODULATIONS = ("oqpsk", "bpsk")


class SinrConfig(_Section):
    """Link budget and reception of the ``sinr`` channel."""

    tx_power_dbm: float = Field(0.0, ge=-100, le=60, description="transmit power of every agent (dBm)")
    reference_loss_db: float = Field(
        40.0, ge=0, le=200, description="path loss at the reference distance (dB; 40 dB is free space at 1 m, 2.4 GHz)")
    reference_distance_m: float = Field(
        1.0, gt=0, description="reference distance d0 of the log-distance path loss (m)"
    )
    path_loss_exponent: float = Field(
        3.0, gt=0, le=10, description="log-distance exponent n: PL = PL0 + 10 n log10(d / d0)"
    )
    shadowing_sigma_db: float = Field(0.0, ge=0, le=30, description="log-normal shadowing per link (dB; 0: none)")
    shadowing_decorrelation_m: float | None = Field(
        20.0, gt=0, description="shadowing as a field of the link's two ends: correlation exp(-d / d_corr) in "
        "the distance d the ends are displaced, summed over both (Gudmundson 1991 at each end; receivers 1 m "
        "apart: 0.95 at 20 m); none: per link, correlated in time instead (shadowing_correlation_s)")
    shadowing_correlation_s: float = Field(
        10.0,
        gt=0,
        description="with shadowing_decorrelation_m = none: the autocorrelation exp(-dt / tau) in time",
    )
    fading: Literal["none", "rayleigh", "nakagami"] = Field(
        "none", description="per-packet fading of the received power at each receiver"
    )
    nakagami_m: float = Field(1.0, ge=0.5, le=100, description="Nakagami shape m (1: Rayleigh)")
    bandwidth_hz: float = Field(2e6, gt=0, description="receiver bandwidth (for the thermal noise floor)")
    noise_figure_db: float = Field(10.0, ge=0, le=40, description="receiver noise figure (dB)")
    sensitivity_dbm: float = Field(
        -106.58, ge=-200, le=60, description="a packet whose received power is below this is not received (dBm; "
        "ns-3 LrWpanPhy's default: below the O-QPSK curve, so a link fades along it, no hard disc)"
    )
    reception: Literal["per", "threshold"] = Field(
        "per",
        description="per: success with probability prod over the airtime's pieces of (1 - BER(SINR))^bits; "
        "threshold: received when the SINR stays >= sinr_threshold_db over the whole airtime",
    )
    modulation: Literal["oqpsk", "bpsk"] = Field(
        "oqpsk", description="BER curve of reception = per: oqpsk (IEEE 802.15.4 2.4 GHz O-QPSK with DSSS), bpsk"
    )
    sinr_threshold_db: float = Field(5.0, ge=-30, le=60, description="SINR a packet needs (reception = threshold, dB)")
    sync_sinr_db: float = Field(
        -5.0, ge=-30, le=60, description="an idle receiver locks onto a frame whose SINR at its start is at least "
        "this (dB); it then receives that frame only, every other frame that starts meanwhile is interference "
        "to it (cause receiver_busy)")
    capture: Literal["none", "preamble"] = Field(
        "none", description="none: the first frame locked keeps the receiver; preamble: a frame that starts during "
        "the locked frame's preamble (preamble_s) at least capture_db stronger takes the lock")
    capture_db: float = Field(3.0, ge=0, le=60, description="capture = preamble: the power margin (dB)")
    preamble_s: float = Field(
        160e-6, ge=0, description="the synchronisation header's airtime (s; 802.15.4 2.4 GHz: 5 octets, 160 us)")
    interference_floor_db: float = Field(
        10.0,
        ge=0,
        le=60,
        description="transmissions whose mean power is this far below the noise floor are neglected at a receiver (dB)",
    )

    @property
    def noise_dbm(self) -> float:
        """Thermal noise floor: -174 dBm/Hz + 10 log10(bandwidth) + noise figure."""
        import math

        return -174.0 + 10.0 * math.log10(self.bandwidth_hz) + self.noise_figure_db


class CsmaConfig(_Section):
    """Unslotted CSMA/CA as in IEEE 802.15.4 (defaults: 2.4 GHz O-QPSK, 16 us symbols)."""

    cca_threshold_dbm: float = Field(
        -95.0, ge=-200, le=60, description="energy at or above this during the CCA makes the channel busy (dBm)"
    )
    cca_mode: Literal["energy", "carrier", "energy_or_carrier"] = Field(
        "energy_or_carrier", description="802.15.4's CCA modes 1, 2 and 3: busy on energy >= cca_threshold_dbm; on a "
        "frame the radio is receiving (locked onto) during the CCA; or on either (ns-3's LrWpanPhy)")
    cca_sense: Literal["window", "end"] = Field(
        "window", description="what a CCA senses: window, the energy and frames present at any time of its cca_s "
        "(the standard's 8-symbol assessment); end, only those present as it ends (ns-3's LrWpanPhy)")
    min_be: int = Field(3, ge=0, le=8, description="macMinBE: first backoff exponent")
    max_be: int = Field(5, ge=0, le=8, description="macMaxBE: largest backoff exponent")
    max_backoffs: int = Field(4, ge=0, le=5, description="macMaxCSMABackoffs: busy CCAs before the packet is dropped")
    backoff_unit_s: float = Field(320e-6, gt=0, description="aUnitBackoffPeriod (20 symbols)")
    cca_s: float = Field(128e-6, gt=0, description="CCA duration (8 symbols)")
    turnaround_s: float = Field(
        192e-6, ge=0, description="receive-to-transmit turnaround after an idle CCA (12 symbols)"
    )

    @model_validator(mode="after")
    def _be_order(self):
        if self.min_be > self.max_be:
            raise ValueError(f"min_be: must be <= max_be ({self.max_be}), got {self.min_be}")
        return self


class JammerConfig(_Section):
    """A jammer that emits power (``medium.channel = "sinr"``)."""

    position_m: Point | None = Field(None, description="where the jammer stands (or waypoints_m)")
    waypoints_m: list[Point] = Field(
        [], description="a trajectory: the jammer flies through these points in order at speed_mps"
    )
    altitude_m: float = Field(0.0, ge=-1e6, le=1e6, description="the jammer's altitude (m; the agents' datum): "
                              "distances to it are 3-D")
    speed_mps: float = Field(0.0, ge=0, description="speed along waypoints_m")
    loop: bool = Field(False, description="back to the first waypoint after the last (else it stays at the last)")
    power_dbm: float = Field(..., ge=-100, le=90, description="emitted power (dBm), seen through the same path loss")
    behaviour: Literal["constant", "pulse", "random", "reactive"] = Field("constant", description="when it emits")
    on_s: float = Field(1.0, gt=0, description="pulse: emitting time per cycle (s)")
    off_s: float = Field(1.0, gt=0, description="pulse: silent time per cycle (s)")
    mean_on_s: float = Field(1.0, gt=0, description="random: mean of the exponential on durations (s)")
    mean_off_s: float = Field(1.0, gt=0, description="random: mean of the exponential off durations (s)")
    sense_threshold_dbm: float = Field(
        -90.0, ge=-200, le=60, description="reactive: a transmission received at or above this triggers a burst"
    )
    sense_time_s: float = Field(
        160e-6, ge=0, description="reactive: how much of a frame it must hear before it knows it is one (s; "
        "160 us: an 802.15.4 synchronisation header); a shorter frame is not sensed")
    reaction_delay_s: float = Field(
        50e-6, ge=0, description="reactive: from the end of the sensing to the burst"
    )
    burst_s: float = Field(2e-3, gt=0, description="reactive: length of a burst (s)")
    active_s: Pair = Field((0.0, 1e300), description="[start, end) of the jammer's life (s)")

    @model_validator(mode="after")
    def _where(self):
        if (self.position_m is None) == (not self.waypoints_m):
            raise ValueError("position_m or waypoints_m: give exactly one (a fixed position, or a trajectory)")
        if self.waypoints_m and len(self.waypoints_m) >= 2 and self.speed_mps <= 0:
            raise ValueError("speed_mps: a jammer with several waypoints needs a speed > 0")
        if not self.active_s[0] < self.active_s[1]:
            raise ValueError(f"active_s: start must be before end, got {list(self.active_s)}")
        return self
