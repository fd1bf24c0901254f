"""Explicit pyarrow schemas of the run folder's Parquet files, with units.

Each field carries ``unit`` and ``description`` in its metadata; docs/schema.md
is generated from these definitions (``python -m cosim.recording.schema``) so the two
cannot drift apart.
"""

from __future__ import annotations

import pyarrow as pa

from cosim.config.radio import CAUSES

__all__ = ["AGENTS", "EVENTS", "METRICS", "ESTIMATES", "SCHEMAS", "EVENT_KINDS"]


def _f(name: str, typ: pa.DataType, unit: str, desc: str, nullable: bool = False) -> pa.Field:
    return pa.field(name, typ, nullable=nullable, metadata={"unit": unit, "description": desc})


AGENTS = pa.schema(
    [
        _f("t_s", pa.float64(), "s", "simulated time of the sample"),
        _f("agent", pa.int32(), "1", "agent index, 0-based"),
        _f("x_m", pa.float64(), "m", "true position x"),
        _f("y_m", pa.float64(), "m", "true position y"),
        _f("vx_mps", pa.float64(), "m/s", "the vehicle's ground velocity at t_s (the point model: the displacement of "
           "the step that ended at t_s / h; 0 at t = 0)"),
        _f("vy_mps", pa.float64(), "m/s", "as vx_mps, y component"),
        _f("n_neighbors", pa.int32(), "1", "agents j with a_ij >= P_T (after jamming) at t_s"),
        _f("isolated", pa.bool_(), "1", "the isolation test fired in the step that ended at t_s"),
        _f("f1", pa.float64(), "m/s", "f1 (destination) used in that step; 0 before movement starts"),
        _f("f2", pa.float64(), "m/s", "f2 (jam avoidance) used in that step"),
        _f("f3", pa.float64(), "m/s", "f3 (edge following) used in that step"),
        _f("known_jams", pa.int32(), "1", "jam points this agent knows at t_s"),
        _f("n_table", pa.int32(), "1", "neighbour-table entries the agent holds at t_s (lockstep: n_neighbors)"),
        _f("energy_j", pa.float64(), "J", "energy used since the start (energy.model; null without one)",
           nullable=True),
        _f("z_m", pa.float64(), "m", "true altitude (swarm.altitude_m; held with controller.dimensions = 2)"),
        _f("vz_mps", pa.float64(), "m/s", "vertical ground velocity at t_s (0 while the altitude is held)"),
    ]
)

EVENT_KINDS = [
    "isolated",
    "jam_detected",
    "reconnected",
    "jam_sent",
    "jam_learned",
    "waypoint_reached",
    "stop_rule_met",
    "collision",
    "battery_reserve",
]

EVENTS = pa.schema(
    [
        _f("t_s", pa.float64(), "s", "simulated time of the event"),
        _f("agent", pa.int32(), "1", "agent index, -1 for a swarm-level event"),
        _f("kind", pa.dictionary(pa.int8(), pa.string()), "", "one of: " + ", ".join(EVENT_KINDS)),
        _f("x_m", pa.float64(), "m", "agent (or centroid) position x at the event"),
        _f("y_m", pa.float64(), "m", "agent (or centroid) position y at the event"),
        _f("jam_x_m", pa.float64(), "m", "jam location x (jam events), else null", nullable=True),
        _f("jam_y_m", pa.float64(), "m", "jam location y (jam events), else null", nullable=True),
        _f("peer", pa.int32(), "1", "the agent it was learned from (jam_learned), else null", nullable=True),
        _f(
            "hops",
            pa.int32(),
            "1",
            "hops the jam point travelled from its detector (jam_learned, jam_sent), else null",
            nullable=True,
        ),
        _f("latency_s", pa.float64(), "s", "time since the jam was detected (jam_learned), else null", nullable=True),
        _f(
            "waypoint",
            pa.int32(),
            "1",
            "waypoint_reached: the index of the waypoint reached (agent -1: the swarm's "
            "true centroid; an agent: its own estimate); else null",
            nullable=True,
        ),
        _f("z_m", pa.float64(), "m", "agent (or centroid) altitude at the event"),
    ]
)

METRICS = pa.schema(
    [
        _f("t_s", pa.float64(), "s", "simulated time of the sample"),
        _f("J_n", pa.float64(), "1", "mean phi_ij over neighbour pairs (NaN with no pair)"),
        _f("r_n", pa.float64(), "m", "mean r_ij over neighbour pairs (NaN with no pair)"),
        _f("J_n_literal", pa.float64(), "1", "eq. (22) with its printed 2n|N_i| denominator"),
        _f("r_n_literal", pa.float64(), "m", "eq. (23) with its printed 2n|N_i| denominator"),
        _f("n_links", pa.int32(), "1", "neighbour pairs (a_ij >= P_T after jamming)"),
        _f("n_components", pa.int32(), "1", "connected components of the link graph"),
        _f("algebraic_connectivity", pa.float64(), "1", "second-smallest Laplacian eigenvalue of the link graph"),
        _f("centroid_x_m", pa.float64(), "m", "swarm centroid x"),
        _f("centroid_y_m", pa.float64(), "m", "swarm centroid y"),
        _f("min_pair_distance_m", pa.float64(), "m", "smallest inter-agent distance"),
        _f(
            "J_n_perceived",
            pa.float64(),
            "1",
            "mean perceived phi over the agents' table entries: measured quality x g(distance from own "
            "position to the sent one) (lockstep: J_n)",
        ),
        _f("r_n_perceived", pa.float64(), "m", "mean distance over the agents' table entries (lockstep: r_n)"),
        _f("n_table_entries", pa.int32(), "1", "table entries over all agents (directed; lockstep: 2 n_links)"),
        _f("mean_entry_age_s", pa.float64(), "s", "mean age of the table entries (lockstep: 0)"),
        _f("known_jams_mean", pa.float64(), "1", "mean number of jam points an agent knows"),
    ]
)

PACKET_KINDS = ["beacon", "jam", "message"]

PACKETS = pa.schema(
    [
        _f("t_tx_s", pa.float64(), "s", "transmission time"),
        _f("t_rx_s", pa.float64(), "s", "arrival time (delivered packets), else null", nullable=True),
        _f("src", pa.int32(), "1", "sender"),
        _f("dst", pa.int32(), "1", "candidate receiver"),
        _f("kind", pa.dictionary(pa.int8(), pa.string()), "", "one of: " + ", ".join(PACKET_KINDS)),
        _f("seq", pa.int64(), "1", "sender's packet sequence number"),
        _f("distance_m", pa.float64(), "m", "sender-receiver distance at transmission"),
        _f("p_receive", pa.float64(), "1", "reception probability used for the draw"),
        _f("jammed", pa.bool_(), "1", "the link touched a jamming area, or an end was inside one"),
        _f("inside", pa.bool_(), "1", "the sender or the receiver was inside a jamming area (p = 0)"),
        _f("delivered", pa.bool_(), "1", "the Bernoulli draw succeeded"),
        _f("admitted", pa.bool_(), "1", "delivered and accepted by the receiver (measured quality >= P_T by default)"),
        _f("delay_s", pa.float64(), "s", "t_rx_s - t_tx_s (delivered packets), else null", nullable=True),
        _f(
            "quality_measured",
            pa.float64(),
            "1",
            "the link quality the receiver measured (receiver.quality: exact a x jamming factor, rssi with "
            "log-normal noise, or prr the reception ratio of the sender's recent beacons), delivered packets; "
            "else null",
            nullable=True,
        ),
        _f(
            "t_gen_s",
            pa.float64(),
            "s",
            "when the packet was generated (sinr: before queueing and channel access; the other channels: t_tx_s)",
        ),
        _f(
            "cause",
            pa.dictionary(pa.int8(), pa.string()),
            "",
            "what happened at this receiver, one of: " + ", ".join(CAUSES) + " (lost: the paper channel's draw "
            "failed; sinr: below_sensitivity, sinr (the SINR fell short: interference or noise), half_duplex (the "
            "receiver was transmitting), dropped_busy / dropped_queue (the packet never went on air: radio busy or "
            "channel access failed / transmit queue full))",
        ),
        _f("sinr_db", pa.float64(), "dB", "sinr: the lowest SINR over the airtime; else null", nullable=True),
        _f(
            "interferer_agent",
            pa.int32(),
            "1",
            "sinr, cause sinr: the strongest interfering agent where the SINR was lowest, else null",
            nullable=True,
        ),
        _f(
            "interferer_jammer",
            pa.int32(),
            "1",
            "sinr, cause sinr: the strongest jammer (index into [[jammers]]) where the SINR was lowest, else null",
            nullable=True,
        ),
        _f("bytes_on_air", pa.int32(), "B", "the frame's length on air: its bytes and the phy's header (medium.phy; "
           "dropped packets: the length they would have had)"),
    ]
)

ESTIMATES = pa.schema(
    [
        _f("t_s", pa.float64(), "s", "simulated time of the sample"),
        _f("agent", pa.int32(), "1", "whose estimate (lockstep: -1, the one global list)"),
        _f(
            "cluster",
            pa.int32(),
            "1",
            "cluster of its known jam points (single linkage within localisation.cluster_distance_m)",
        ),
        _f("x_m", pa.float64(), "m", "estimated centre x (recency-weighted mean of the cluster's points)"),
        _f("y_m", pa.float64(), "m", "estimated centre y"),
        _f("radius_m", pa.float64(), "m", "largest distance from the centre to a point of the cluster"),
        _f("hull_area_m2", pa.float64(), "m^2", "area of the points' convex hull (0 below three points)"),
        _f("n_points", pa.int32(), "1", "jam points in the cluster"),
        _f("mean_age_s", pa.float64(), "s", "mean time since their detection"),
    ]
)

SCHEMAS = {"agents": AGENTS, "events": EVENTS, "metrics": METRICS, "packets": PACKETS, "estimates": ESTIMATES}


def markdown() -> str:
    """The schema reference as Markdown (docs/schema.md)."""
    out = [
        "# Parquet schema of a run folder",
        "",
        "Generated from `cosim/recording/schema.py` by `python -m cosim.recording.schema > docs/schema.md`; "
        "a test checks the two agree. Every file's key-value metadata holds "
        "`cosim.config` (the resolved config, JSON), `cosim.seed` and `cosim.version`.",
        "",
    ]
    for name, schema in SCHEMAS.items():
        out += [f"## {name}.parquet", "", "| column | type | unit | nullable | meaning |", "|---|---|---|---|---|"]
        for f in schema:
            md = {k.decode(): v.decode() for k, v in (f.metadata or {}).items()}
            null = "yes" if f.nullable else "no"
            out.append(f"| `{f.name}` | {f.type} | {md.get('unit', '')} | {null} | {md.get('description', '')} |")
        out.append("")
    out += ["## protocol.parquet", "",
            "Written only by a run with `protocols` (docs/protocols.md): one row per `provider.log(...)` call.",
            "", "| column | type | unit | nullable | meaning |", "|---|---|---|---|---|",
            "| `t_s` | double | s | no | simulated time of the call |",
            "| `agent` | int32 | 1 | no | the agent whose protocol instance logged it |",
            "| `protocol` | dictionary<values=string, indices=int8> |  | no | the protocol's class name |",
            "| (declared) | double, int64, bool or string |  | yes | each column a protocol declares in its "
            "`columns`; null in the rows of protocols that do not declare it, or left it out |", ""]
    return "\n".join(out)


if __name__ == "__main__":
    print(markdown(), end="")
