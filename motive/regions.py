"""Which area of the table an object lies in: one definition for perception and the skills.

An area (storage, assembly, basket) is perceived as a centre and an xy extent in the base
frame; an object lies in the area whose footprint (centre +- half the extent) holds the
object's xy. The basket wins over a flat area under it (it may stand on one). Perception's
task scalars (``assembled``, ``pieces_in_storage``, ...) and the executive's choice of which
piece to take both use :func:`area_containing`, so the goals and the skills never disagree
on where a piece is.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

AREAS = ("storage_area", "assembly_area", "basket")

Area = tuple[str, Sequence[float], Sequence[float]]  # class, centre xy(z), extent xy(z)


def in_footprint(xy: Sequence[float], centre: Sequence[float], size: Sequence[float], margin: float = 0.0) -> bool:
    """Does the footprint ``centre`` +- ``size``/2, shrunk by ``margin`` on every side (grown
    when negative), hold ``xy``?"""
    return abs(xy[0] - centre[0]) <= size[0] / 2 - margin and abs(xy[1] - centre[1]) <= size[1] / 2 - margin


def area_containing(xy: Sequence[float], areas: Iterable[Area]) -> str:
    """The class of the area whose footprint holds ``xy`` ('' if none); the basket first."""
    found = ""
    for cls, centre, size in areas:
        if cls not in AREAS:
            continue
        if in_footprint(xy, centre, size):
            if cls == "basket":
                return cls
            found = found or cls
    return found
