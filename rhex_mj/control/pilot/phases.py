"""The pilot's phases, in the order a flight goes through them, each with the name a user reads.

``Phase`` is an ``IntEnum``: its value is the index the log's ``phase`` column has always held
(``stand`` 0, ``walk`` 1, ... ``failed`` 8) and its ``label`` the word summaries and captions
show (``final_phase = "take-off"``), so logs and summaries read as they did when phases were
plain integers.
"""

from __future__ import annotations

from enum import IntEnum


class Phase(IntEnum):
    """One phase of a mission; ``label`` is its name in logs, summaries and captions."""

    STAND = 0
    WALK = 1
    TAKEOFF = 2
    CLIMB = 3
    CRUISE = 4
    DESCEND = 5
    LAND = 6
    REFUSED = 7
    FAILED = 8

    @property
    def label(self) -> str:
        return PHASES[self]

    @property
    def on_ground(self) -> bool:
        """Before the flight or after it: the gait or a glide moves the legs, the pilot watches."""
        return ON_GROUND[self]

    @property
    def ended(self) -> bool:
        """The mission will not fly (refused) or stopped flying (failed)."""
        return self in (Phase.REFUSED, Phase.FAILED)


PHASES = ("stand", "walk", "take-off", "climb", "cruise", "descend", "land", "refused", "failed")
"""The labels in value order: ``PHASES[phase]`` names a phase read back from a log."""

ON_GROUND = tuple(p in (Phase.STAND, Phase.WALK, Phase.REFUSED, Phase.FAILED) for p in Phase)
"""``ON_GROUND[phase]``: ``Phase.on_ground`` as a table (an index is cheaper than a property)."""

TAKEOFFS = ("walk", "halt", "stand")
"""How a flight starts. walk: the fans come on while walking; halt: walk, stop at the take-off
point, take off from standing; stand: the mission starts standing."""
