"""Experiment configuration: TOML -> typed, validated, frozen pydantic models.

A package whose files are its steps, each importing only those above it in this list:

==============  ==============================================================
``base``        the strict frozen base model every section shares, bounded coordinates
``areas``       the jamming areas (rect, disc, polygon), their windows and motions
``radio``       the shared channel's sections: ``[medium.sinr]``, ``[medium.csma]``, jammers
``sections``    one frozen section per concern, units in every name
``messages``    pydantic errors -> one line per problem naming the file and the dotted key
``raw``         TOML read, ``--set`` and dict overrides, copies (no schema)
``run``         ``RunConfig``: the whole config and the checks that span sections
``loading``     ``load_config(source, overrides)``, ``parse_config``
``reference``   every key's reference (docs/config.md, ``python -m cosim.config``)
``warnings``    suspicious but legal set-ups, one line each
==============  ==============================================================

The names below are this package's interface; its modules import one another directly.
"""

from cosim.config.areas import DiscArea, JammingArea, JammingConfig, PolygonArea, RectArea
from cosim.config.base import COORD_LIMIT_M, Coord, Point, _Section
from cosim.config.loading import load_config, parse_config
from cosim.config.messages import format_error as _format_error
from cosim.config.radio import CsmaConfig, JammerConfig, SinrConfig
from cosim.config.raw import (
                              MAX_NESTING,
                              apply_any_overrides,
                              apply_overrides,
                              config_to_dict,
                              copy_data,
                              given_keys,
                              read_toml,
                              set_dotted,
)
from cosim.config.run import RunConfig
from cosim.config.sections import (
                              SPEED_OF_LIGHT_MPS,
                              BeaconConfig,
                              ChannelConfig,
                              ControllerConfig,
                              DestinationConfig,
                              DetectionConfig,
                              FormationConfig,
                              GradientConfig,
                              LocalisationConfig,
                              LockstepConfig,
                              LoggingConfig,
                              MediumConfig,
                              MobilityConfig,
                              MovementConfig,
                              OutputConfig,
                              ReceiverConfig,
                              SharingConfig,
                              SwarmConfig,
                              TimeConfig,
                              folder_name,
)
from cosim.errors import ConfigError

__all__ = ["RunConfig", "ConfigError", "load_config", "parse_config", "apply_overrides", "apply_any_overrides",
           "set_dotted", "given_keys", "read_toml", "config_to_dict", "copy_data", "MAX_NESTING", "folder_name",
           "SPEED_OF_LIGHT_MPS", "COORD_LIMIT_M", "Coord", "Point", "_Section", "_format_error",
           "JammingArea", "JammingConfig", "RectArea", "DiscArea", "PolygonArea", "CsmaConfig", "JammerConfig",
           "SinrConfig", "TimeConfig", "FormationConfig", "SwarmConfig", "DestinationConfig", "ChannelConfig",
           "GradientConfig", "MovementConfig", "ControllerConfig", "DetectionConfig", "LockstepConfig",
           "MediumConfig", "BeaconConfig", "ReceiverConfig", "SharingConfig", "LoggingConfig", "MobilityConfig",
           "OutputConfig", "LocalisationConfig"]
