"""Pure mathematics of the paper's model: channel, jamming geometry, links,
controllers and metrics.

numpy only (networkx for graph metrics). No simpy, no cosim, no I/O, no
clock, no global state: functions take arrays and parameters and return
arrays. A test fails if this package imports simpy or cosim.
"""
