"""Behaviours: the controller an agent runs, and the extension point for your own.

A behaviour turns what the agents know into what they do: ``step(views)``
takes ``cosim.models.step.AgentViews`` (for m agents at once: own position,
velocity and previous step; one row per link with the peer's position as
the agent knows it, its velocity, age and quality; the nearest known jam
point and how many it knows; the destination; who may be declared isolated)
and returns a ``cosim.models.step.Step`` (the step computed, the displacement taken
over the next control period, who is isolated, f1..f3 for the log). Both
engines call it: lockstep with oracle views (true neighbours), des with each
agent's own table.

The default, ``"paper"``, is the paper's controller (``cosim.models.step.paper_step``).
A config names another with ``controller.behaviour = "package.module:Name"``:
``Name`` is a subclass of ``Behaviour`` (or any class with the same
constructor and ``step``), imported from a trusted place when a run starts
(``cosim.plugins``); it gets the agents' view of the config (``AgentConfig``)
unless its class declares ``oracle = True``. The engine
does what the step says: it records a jam point where an agent is isolated,
shares it, and moves every agent by ``taken``. docs/behaviours.md has a
worked example.
"""

from __future__ import annotations

import numpy as np

from cosim.models.controllers import adaptive_turn
from cosim.models.step import AgentViews, Step, StepParams, paper_step
from cosim.plugins import SPEC, load_object

__all__ = ["Behaviour", "PaperBehaviour", "AgentConfig", "load_behaviour", "check_behaviour_name", "make_behaviour",
           "behaviour_oracle", "step_params", "BUILTIN"]


class AgentConfig:
    """What a behaviour may read of the run's config: what an agent knows by design (its
    controller and options, the control period, its vehicle, the destination and mission, the
    detection and receiver settings, its beacon, the paper's channel constants, the swarm's size
    and the jam points given to it in advance), and nothing an agent could not know: not the
    jamming areas or the jammers, not the other agents' start positions, not the seed or the
    medium. Reading anything else raises AttributeError naming the way out: a behaviour class
    with ``oracle = True`` gets the whole config, and run.json lists it among the oracles."""

    SECTIONS = ("controller", "time", "vehicle", "destination", "detection", "receiver", "beacon", "channel")

    def __init__(self, config):
        object.__setattr__(self, "_cfg", config)

    def __getattr__(self, name):
        if name in AgentConfig.SECTIONS:
            return getattr(self._cfg, name)
        if name == "n_agents":
            return self._cfg.n_agents
        if name == "known_jam_points_m":
            return tuple(self._cfg.jamming.known_points_m)
        raise AttributeError(
            f"config.{name}: a behaviour sees what an agent knows ({', '.join(AgentConfig.SECTIONS)}, n_agents, "
            "known_jam_points_m), not the ground truth; a behaviour class with oracle = True gets the whole config "
            "(run.json lists it as an oracle)")

    def __setattr__(self, name, value):
        raise AttributeError("the config a behaviour gets is read-only")

    def __dir__(self):
        return [*AgentConfig.SECTIONS, "n_agents", "known_jam_points_m"]


class Behaviour:
    """Base class of behaviours. ``params`` are the paper's constants from the config
    (``cosim.models.step.StepParams``); ``config`` what an agent may know of the run's config
    (``AgentConfig``), or the whole frozen run config when the class says ``oracle = True``."""

    #: True: this behaviour reads the whole config (the ground truth too); run.json lists it
    oracle = False

    def __init__(self, params: StepParams, config):
        self.params = params
        self.config = config

    def step(self, views: AgentViews) -> Step:  # pragma: no cover - the interface
        raise NotImplementedError


class PaperBehaviour(Behaviour):
    """The paper's controller: gradient + movement, isolation test, back-off. With
    ``controller.movement.turn = "adaptive"`` it keeps each agent's turn direction for the
    encounter it is in (``cosim.models.controllers.adaptive_turn``), or takes the one its
    protocols agreed on (``views.turn_hint``: cosim.protocols.agreed_turn)."""

    def __init__(self, params: StepParams, config):
        super().__init__(params, config)
        self.adaptive = params.movement.turn == "adaptive"
        self.signs = np.zeros(config.n_agents if config is not None else 0, dtype=np.int64)

    def step(self, views: AgentViews) -> Step:
        if not self.adaptive:
            return paper_step(views, self.params)
        ids = np.arange(views.m) if views.agent is None else np.asarray(views.agent)
        mp = self.params.movement
        if views.t_s >= self.params.movement_start_s - 1e-9 * self.params.h_s:
            signs = adaptive_turn(views.position, views.destination, views.nearest_jam,
                                  views.nearest_jam_distance_m, mp, self.signs[ids])
            if views.turn_hint is not None:  # a sense the agent's protocols agreed on (cosim.protocols)
                hint = np.asarray(views.turn_hint)
                signs = np.where((signs != 0) & (hint != 0), hint, signs)
            self.signs[ids] = signs
        return paper_step(views, self.params, self.signs[ids])


BUILTIN = {"paper": PaperBehaviour}


def check_behaviour_name(spec: str) -> None:
    """The name's form only, importing nothing (what validating a config checks): ValueError
    otherwise."""
    if spec not in BUILTIN and not SPEC.match(spec):
        raise ValueError(f"'{spec}' is neither a built-in behaviour ({', '.join(BUILTIN)}) "
                         "nor 'package.module:Name'")


def load_behaviour(spec: str) -> type:
    """The class a ``controller.behaviour`` value names; ValueError with the reason otherwise."""
    if spec in BUILTIN:
        return BUILTIN[spec]
    check_behaviour_name(spec)
    obj = load_object(spec)  # only from where the user trusts (cosim/plugins.py)
    if not isinstance(obj, type) or not callable(getattr(obj, "step", None)):
        raise ValueError(f"'{spec}' is not a class with a step(views) method")
    return obj


def step_params(cfg, sc) -> StepParams:
    """The paper's step constants of a run."""
    grad = cfg.controller.gradient
    det = cfg.detection
    return StepParams(
        channel=sc.channel,
        movement=sc.movement,
        h_s=cfg.time.control_period_s,
        gain=grad.gain,
        direction=grad.direction,
        repeat=cfg.movement_repeat,
        movement_start_s=cfg.controller.movement.start_s,
        detection=det.enabled,
        isolation_test=det.isolation_test,
        reverse_factor=det.reverse_factor,
        evidence_window_s=cfg.time.control_period_s if det.evidence == "last_tick" else float("inf"),
        backoff=det.backoff,
        min_backoff_m=sc.movement.a_m * cfg.time.control_period_s,
    )


def make_behaviour(cfg, sc) -> Behaviour:
    """The run's behaviour object: given the agents' view of the config, or the whole config if
    its class declares ``oracle = True``."""
    cls = load_behaviour(cfg.controller.behaviour)
    return cls(step_params(cfg, sc), cfg if getattr(cls, "oracle", False) else AgentConfig(cfg))


def behaviour_oracle(cfg) -> list[str]:
    """run.json's oracle line for a behaviour that declares itself one (``oracle = True``)."""
    cls = load_behaviour(cfg.controller.behaviour)
    if not getattr(cls, "oracle", False):
        return []
    return [f"controller.behaviour = \"{cfg.controller.behaviour}\" declares oracle = True: it reads the whole "
            "config (jamming geometry, jammers, every start position)"]
