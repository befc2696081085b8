"""The hybrid pilot, as a package: one module per thing the pilot is made of.

- ``phases``: ``Phase`` (an ``IntEnum`` with ``.label``; the log keeps its integer value) and the
  take-off kinds;
- ``plan``: the typed inputs, ``FlightPlan`` (where) and ``Gains`` (how, with every threshold);
- ``airframe``: what the compiled model says about flying (``Airframe``, bounding boxes,
  angular momentum);
- ``legs``: the leg patterns (``Glide`` on the ground; in flight ``Pairs`` and the loops that
  steer them, ``FlightLegs``);
- ``preflight``: the checks that refuse a design before take-off;
- ``pilot``: ``Pilot``, the controller, one method per phase, returning a ``Command`` per event.

Everything a mission or a test needs is importable from here:
``from rhex_mj.control.pilot import Pilot, Phase, FlightPlan, Gains, Airframe``.
"""

from rhex_mj.control.pilot.airframe import Airframe, angular_momentum_y, geom_bounds, robot_bodies
from rhex_mj.control.pilot.legs import (FLYWHEEL, FRONT, PAIRS, TAB, WHEEL, FlightLegs, Glide, Pairs,
                                        smoothstep)
from rhex_mj.control.pilot.phases import PHASES, TAKEOFFS, Phase
from rhex_mj.control.pilot.pilot import Pilot
from rhex_mj.control.pilot.plan import FlightPlan, Gains
from rhex_mj.physics.sim import Command

STAND, WALK, TAKEOFF, CLIMB, CRUISE, DESCEND, LAND, REFUSED, FAILED = Phase
"""The phases by their old constant names (``Phase.CLIMB`` is ``CLIMB``)."""

__all__ = ["Airframe", "Command", "FlightLegs", "FlightPlan", "Gains", "Glide", "Pairs", "Phase", "Pilot",
           "PHASES", "TAKEOFFS", "PAIRS", "FRONT", "WHEEL", "FLYWHEEL", "TAB", "angular_momentum_y",
           "geom_bounds", "robot_bodies", "smoothstep", "STAND", "WALK", "TAKEOFF", "CLIMB", "CRUISE",
           "DESCEND", "LAND", "REFUSED", "FAILED"]
