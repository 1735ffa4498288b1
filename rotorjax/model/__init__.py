"""Model description: materials, shaft sections, disks, support elements (bearings, housings,
any type registered with `register_support`: the `SupportElement` interface); the field table;
TOML loading; value paths."""

from ._build import load_model, rotor_from_dict
from ._fields import FIELDS, Field, field, field_of_path
from ._journal import JournalBearing
from ._paths import check_path, get_value, replace_values, value_paths
from ._rotor import BEARING_FIELDS, STRUCTURES, Disk, Layer, Material, Rotor, Section
from ._support_base import SupportElement, register_support, support_type, support_types, unregister_support
from ._supports import Bearing, Housing, interpolate, table_range, warn_outside_tables

__all__ = [
    "BEARING_FIELDS",
    "FIELDS",
    "STRUCTURES",
    "Bearing",
    "Disk",
    "Field",
    "Housing",
    "JournalBearing",
    "Layer",
    "Material",
    "Rotor",
    "Section",
    "SupportElement",
    "check_path",
    "field",
    "field_of_path",
    "get_value",
    "interpolate",
    "load_model",
    "register_support",
    "replace_values",
    "rotor_from_dict",
    "support_type",
    "support_types",
    "table_range",
    "unregister_support",
    "value_paths",
    "warn_outside_tables",
]
