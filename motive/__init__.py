"""Motive: the shared library every Motive process uses (messages, keys, bus, service runner)."""

__version__ = "0.1.0"
