"""Errors raised for bad input. Every one is a `ValueError` subclass with a one-line message."""

from __future__ import annotations


class RotorjaxError(ValueError):
    """Base class of every input error rotorjax raises on purpose."""


class ModelError(RotorjaxError):
    """A rotor model (file, dict or object) is malformed or physically invalid."""


class AnalysisError(RotorjaxError):
    """An analysis was asked for something it cannot do (bad speed, bad solver, ...)."""
