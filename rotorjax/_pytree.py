"""Immutable pytree dataclasses: numeric fields are leaves, fields marked `static()` are metadata."""

from __future__ import annotations

import dataclasses

import jax


def static(**kwargs):
    """A dataclass field that is static metadata (part of the treedef, not a leaf)."""
    return dataclasses.field(metadata={"static": True}, **kwargs)


def pytree_dataclass(cls):
    """Make `cls` a frozen dataclass registered as a JAX pytree."""
    cls = dataclasses.dataclass(frozen=True)(cls)
    fields = dataclasses.fields(cls)
    data = [f.name for f in fields if not f.metadata.get("static", False)]
    meta = [f.name for f in fields if f.metadata.get("static", False)]
    jax.tree_util.register_dataclass(cls, data_fields=data, meta_fields=meta)
    return cls
