"""The legs' patterns: glides on the ground and the flight pattern of three left/right pairs.

Each pattern commands the hip servos at the pilot's events: the set-angle where the pattern is
now and the set-speed that carries it to where the pattern is at the next event, so MuJoCo's
intvelocity servo integrates the motion exactly in between. A pattern writes its leg commands
into the event's ``Command`` (``command.hip(leg, angle, speed)``); the simulation applies it.

Why the flight pattern is what it is (every number computed from the model, nothing typed in):

- **pairs half a turn apart**: a spinning leg is a pendulum under thrust, and its swinging CoM
  torques the body. The two legs of a spinning pair fly half a turn apart, so their combined
  CoM stays on the hip axis whatever their common angle: the body feels no torque from their
  spinning, only the motors' torque;
- **tabs**: only thrust acting through a CoM offset can change the robot's angular momentum in
  the air. A tab pair tilted a little off the trim moves the CoM off the thrust line, and the
  thrust then torques the body: the pilot steers the robot's angular momentum with it.
"""

from __future__ import annotations

import math

from collections.abc import Callable

from rhex_mj.control.gait import TWO_PI, nearest_turn
from rhex_mj.control.pilot.airframe import Airframe
from rhex_mj.control.pilot.plan import Gains
from rhex_mj.physics.sim import Command

PAIRS = ((0, 1), (2, 3), (4, 5))
"""Left/right leg pairs (indices into ``model.LEGS``): front, middle, rear."""
FRONT = 0
"""The front pair, the wheel: the pitch PD's torque goes through its hip motors."""

WHEEL, FLYWHEEL, TAB = "wheel", "flywheel", "tab"
"""The roles a pair can fly in (see ``Pairs``)."""


def smoothstep(s: float) -> float:
    """0 -> 1 with zero slope at both ends (for glides without a jolt)."""
    if s <= 0.0:
        return 0.0
    if s >= 1.0:
        return 1.0
    return s * s * (3.0 - 2.0 * s)


class Glide:
    """Every leg from its set-angle to ``target`` at constant speed, then held (on the ground)."""

    def __init__(self, t0: float, start, target, seconds: float):
        self.t0, self.span = t0, seconds
        self.start = [float(a) for a in start]
        self.target = [float(a) for a in target]

    def command(self, out: Command, t: float, dt: float) -> bool:
        """Command the legs into ``out``; True once the glide is over (the legs then hold still)."""
        s0 = min(1.0, (t - self.t0) / self.span) if self.span > 0 else 1.0
        s1 = min(1.0, (t + dt - self.t0) / self.span) if self.span > 0 else 1.0
        hips = out.hips
        for leg, (a, b) in enumerate(zip(self.start, self.target)):
            hips[leg] = (a + s0 * (b - a), (s1 - s0) * (b - a) / dt)
        return s0 >= 1.0


class Pairs:
    """The flight pattern: each left/right pair about a common angle, in one of three roles.

    - ``wheel`` (the front pair): half a turn apart; its common speed is the pitch PD's;
    - ``flywheel``: half a turn apart, spinning to hold momentum the legs had (walking take-off);
    - ``tab``: both legs together at a set angle near the trim, moving the CoM a little off the
      thrust line so that the thrust torques the body: the one way to change the robot's
      angular momentum in the air (the pilot uses it to steer the legs' speeds where it wants).

    A pair's half-split (half the angle between its legs) glides from its value at the switch to
    pi/2 + k pi (spinning pairs: equal and opposite moves, no net momentum) or to 0 (tabs). Every
    pair's common angle is integrated event by event at the speed set for the interval."""

    def __init__(self, t0: float, angles, roles: tuple[str, str, str], blend_s: float):
        self.t0, self.blend_s, self.roles = t0, blend_s, roles
        self.t = t0
        self.common, self.split0, self.split1 = [], [], []
        for (left, right), role in zip(PAIRS, roles):
            c, s = 0.5 * (angles[left] + angles[right]), 0.5 * (angles[left] - angles[right])
            self.common.append(c)
            self.split0.append(s)
            self.split1.append(math.pi * round(s / math.pi) if role == TAB else  # legs together
                               math.pi / 2 + math.pi * round((s - math.pi / 2) / math.pi))
        # each half-split once the blend is over (smoothstep at 1), worked out once
        self.split_done = [a + 1.0 * (b - a) for a, b in zip(self.split0, self.split1)]
        self.speed = [0.0, 0.0, 0.0]

    def advance(self, t: float) -> None:
        """Carry every common angle to time t at the speeds it ran since."""
        dt = t - self.t
        common, speed = self.common, self.speed
        common[0] += speed[0] * dt
        common[1] += speed[1] * dt
        common[2] += speed[2] * dt
        self.t = t

    def steer(self, pair: int, angle: float, dt: float, max_speed: float) -> None:
        """Set a pair's speed so its common angle reaches ``angle`` in ``dt`` (speed-limited)."""
        v = (angle - self.common[pair]) / dt
        self.speed[pair] = max(-max_speed, min(max_speed, v))

    def _split(self, p: int, t: float) -> float:
        """Pair p's half-split at time t (blending from its value at the switch to its role's)."""
        x = (t - self.t0) / self.blend_s
        if x >= 1.0:
            return self.split_done[p]
        return self.split0[p] + smoothstep(x) * (self.split1[p] - self.split0[p])

    def pair_angles(self, p: int, t: float) -> tuple[float, float]:
        """(left, right) angles of pair p at time t."""
        c = self.common[p] + self.speed[p] * (t - self.t)
        s = self._split(p, t)
        return c + s, c - s

    def angles(self, t: float) -> list[float]:
        out = [0.0] * 6
        for p, (left, right) in enumerate(PAIRS):
            out[left], out[right] = self.pair_angles(p, t)
        return out

    def blending(self, t: float) -> bool:
        return t - self.t0 < self.blend_s + 1e-9

    def command(self, out: Command, t: float, dt: float, pairs=(0, 1, 2)) -> None:
        """Command the legs of ``pairs`` into ``out`` (a pair not commanded turns on at its last
        speed, as ``advance`` assumes): each leg's angle now and the speed that takes it to its
        angle at the next event."""
        hips = out.hips
        t1 = t + dt
        done = (t - self.t0) / self.blend_s >= 1.0  # then at t1 too
        common, speed, since, since1 = self.common, self.speed, t - self.t, t1 - self.t
        for p in pairs:
            if done:
                s0 = s1 = self.split_done[p]
            else:
                s0, s1 = self._split(p, t), self._split(p, t1)
            c0 = common[p] + speed[p] * since
            c1 = common[p] + speed[p] * since1
            l0, r0 = c0 + s0, c0 - s0
            left, right = PAIRS[p]
            hips[left] = (l0, (c1 + s1 - l0) / dt)
            hips[right] = (r0, (c1 - s1 - r0) / dt)


_FRONT_ONLY = (FRONT,)

MIN_YAW_COS = 0.5
"""A yawed body's legs pitch it by cos(yaw); the correction (1 / cos) is capped at 2."""


class FlightLegs:
    """The legs from lift-off to touchdown: the flight pattern (``Pairs``) and its three loops.

    - **wheel** (every event): the pitch PD's body torque tau is an angular-momentum step tau dt
      that the front pair's hip motors give the legs (and the opposite to the body): the pair's
      speed steps by tau dt / (2 I_leg) (divided by cos(yaw): a yawed body's legs pitch it less);
    - **flywheels** (every ``slow_loop_every``-th event): follow the wheel's speed slowly,
      sharing what it takes up;
    - **tabs** (likewise): the robot's angular momentum H about its CoM is steered to
      ``h_target`` by tilting the tab pairs off their trim angle, which moves the CoM off the
      thrust line: thrust through an offset is the only external torque there is.

    Standing take-off: the front pair splits about the trim angle and becomes the wheel, the
    others are tabs (the split moves the CoM not at all at that angle). Walking take-off: the
    front and middle pairs spin on at the common speed that holds the robot's angular momentum
    ``h0`` with the body's pitch rate brought to 0 (they catch it); the rear pair is the tab.
    Either way the momentum is then steered to 0, so the legs are slow when the robot lands
    (a leg that touches down spinning kicks the body over)."""

    def __init__(self, t0: float, angles, walking: bool, air: Airframe, gains: Gains, h0: float):
        self.air, self.gains = air, gains
        roles = (WHEEL, FLYWHEEL, TAB) if walking else (WHEEL, TAB, TAB)
        self.pairs = legs = Pairs(t0, angles, roles, gains.blend_s)
        spinning = [p for p, r in enumerate(roles) if r != TAB]
        tabs = [p for p, r in enumerate(roles) if r == TAB]
        speed = h0 / (2 * len(spinning) * air.leg_inertia)
        for p in spinning:
            legs.speed[p] = speed
        self.flywheel_speed = speed  # the spinning pairs' speed just after lift-off, rad/s
        tab_legs = [leg for p in tabs for leg in PAIRS[p]]
        trim, self.trim_residual_m = air.trim(tab_legs)
        # a tab's legs sit together at common angle + half-split (a half-split of pi puts both
        # half a turn from the common angle): aim the common angle so the legs sit at the trim
        self.tab_base = {p: nearest_turn(trim - legs.split1[p], legs.common[p]) for p in tabs}
        self.tab_slope = air.com_slope(tab_legs, trim)  # d(CoM x)/d(tab angle), m/rad
        self.h_target = 0.0  # the angular momentum the tabs steer to: land with the legs slow
        self.beat = gains.slow_loop_every  # events since the slow loops last ran (due at once)
        self.momentum: float | None = None  # H at the last tab loop, N m s
        # read at every event: looked up once
        self._cap = gains.max_leg_speed_rad_s
        self._two_inertia = 2.0 * air.leg_inertia
        self._slow_every = gains.slow_loop_every

    def event(self, out: Command, t: float, dt: float, tau: float, yaw: float, thrust_n: float,
              momentum: Callable[[], float]) -> float:
        """One event: the legs' commands into ``out``; returns the wheel's new speed, rad/s.

        ``tau``: the pitch PD's body torque, N m; ``thrust_n``: the thrust now; ``momentum()``:
        the robot's angular momentum about its CoM (asked only when the tabs steer)."""
        legs = self.pairs
        legs.advance(t)
        cap = self._cap
        yaw_cos = max(MIN_YAW_COS, math.cos(yaw))
        w = legs.speed[FRONT] + tau * dt / (self._two_inertia * yaw_cos)
        legs.speed[FRONT] = w = max(-cap, min(cap, w))
        self.beat += 1
        if self.beat < self._slow_every and not legs.blending(t):
            legs.command(out, t, dt, _FRONT_ONLY)
            return w
        g, air = self.gains, self.air
        self.beat = 0
        span = dt * g.slow_loop_every
        share = min(1.0, span / g.share_s)
        tilt = 0.0
        if self.tab_slope and thrust_n > g.tab_min_thrust_to_weight * air.weight_n:
            self.momentum = h = momentum()
            tilt = g.momentum_gain_per_s * (self.h_target - h) / (thrust_n * self.tab_slope)
            tilt = max(-g.max_tab_rad, min(g.max_tab_rad, tilt))
        for p, role in enumerate(legs.roles):
            if role == FLYWHEEL:
                legs.speed[p] += (w - legs.speed[p]) * share
            elif role == TAB:
                legs.steer(p, self.tab_base[p] + tilt, span, g.tab_speed_rad_s)
        legs.command(out, t, dt)
        return w


def paired_up(now: list[float], tolerance_rad: float) -> list[float]:
    """Each pair's raised leg (of two half a turn apart) onto its partner's angle.

    Standing both up at once would send them opposite ways, and with the lower toe on the
    ground that is a yaw couple; the raised leg moves in the air alone instead."""
    out = list(now)
    for left, right in PAIRS:
        if abs(math.remainder(now[left] - now[right], TWO_PI)) > tolerance_rad:
            down, up = sorted((left, right), key=lambda i: abs(math.remainder(now[i], TWO_PI)))
            out[up] = nearest_turn(now[down], now[up])
    return out
