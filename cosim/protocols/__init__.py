"""Protocols shipped with cosim, usable as they are and as examples (docs/protocols.md).

- ``cosim.protocols.agreed_turn:AgreedTurn``: a turn sense round a jamming area that the swarm
  agrees on, carried on the beacons.
"""
