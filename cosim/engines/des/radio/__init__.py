"""The des engine's radio: the medium a packet crosses (candidates, loss, jamming, delay) and
the radios that put packets on it.

==============  ==============================================================
``medium``      the paper, ideal and unit-disk channels: candidates, links, draws,
                counters, the packet log
``beacons``     the radio process on those channels: beacon windows (a single
                beacon is a window of one), flooded reports
``sinr``        the shared channel: transmissions on air, interference, receptions
                resolved in batches
``mac``         the radio on the shared channel: beacon generation, no MAC, ALOHA
                or unslotted CSMA/CA, reports
``jammers``     emitters with a position, a power and a behaviour
==============  ==============================================================
"""
