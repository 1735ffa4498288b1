"""What every measurement kind provides (see `rotorjax.identify.kinds`)."""

from __future__ import annotations

#: keys every [[measurement]] table may have
COMMON_KEYS = ("name", "kind", "note")


class Kind:
    """One measurement kind: how it is read, described and predicted.

    Attributes:
        name: the `kind = "..."` of the config.
        unit: unit of the measured value as printed ("Hz", "m", ...).
        keys: the TOML keys it reads besides `COMMON_KEYS`.
        family: "spectral" (a number from modes, critical speeds or a run-up peak: batched
            with the others of its family by `rotorjax.identify._measurements`) or
            "response" (curves and transfer functions from forced responses:
            `rotorjax.identify.kinds._response`).

    Methods:
        from_table(table, where, ctx): the measurements of one [[measurement]] table (a list;
            one-line `ConfigError`s naming the field and value).
        describe(m): a short description for reports.
        describe_pairing(m, position, whirl): what it was compared with at the fit.
    """

    name = ""
    unit = ""
    keys: tuple = ()
    family = "spectral"

    def from_table(self, table, where, ctx) -> list:  # pragma: no cover - interface
        raise NotImplementedError

    def describe(self, m) -> str:  # pragma: no cover - interface
        raise NotImplementedError

    def describe_pairing(self, m, position: int, whirl_code=None) -> str:
        return self.describe(m)
