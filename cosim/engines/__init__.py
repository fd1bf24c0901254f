"""The engines: a config's model objects (``scenario``), the mission a run flies (``mission``:
the stop rule and a mission's waypoints), the paper's discrete-time loop (``lockstep``) and the
event-driven co-simulation (``des``, a package of its parts). Both engines take a config, its
scenario and a recorder, and write the same tables."""
