"""Model description: materials, shaft sections, disks, bearings; TOML loading; value paths."""

from ._build import load_model, rotor_from_dict
from ._paths import check_path, get_value, replace_values, value_paths
from ._rotor import BEARING_FIELDS, STRUCTURES, Bearing, Disk, Material, Rotor, Section

__all__ = [
    "BEARING_FIELDS",
    "STRUCTURES",
    "Bearing",
    "Disk",
    "Material",
    "Rotor",
    "Section",
    "check_path",
    "get_value",
    "load_model",
    "replace_values",
    "rotor_from_dict",
    "value_paths",
]
