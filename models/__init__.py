"""Pure mathematics of the paper's model: channel, jamming geometry, links,
controllers, the control step over an edge list, and metrics.

numpy only (networkx for graph metrics). No simpy, no cosim, no I/O, no
clock, no global state: functions take arrays and parameters and return
arrays. A test fails if this package imports simpy or cosim.
"""
