"""The verdict on a hybrid mission (pond, wall): what happened, said as a user would say it.

The judge reads the mission as it was flown: the pilot's record (refused, failed, when it lifted
off), the obstacle's watch (wet, touched the face), the simulation's touchdown records (each
physics step in which robot-world contact begins: ``Simulation.touchdowns``) and the 100 Hz log.
Every threshold is a key of the mission file's ``[success]`` section.

- The **landing** is judged on the first contact after lift-off, in the physics step it began:
  its sink speed (not the speed a control tick later, when the legs have already braked the
  body), the pitch then, and where it was.
- A contact before the pilot began its descent is a **crash**, not a landing: the reason gives
  what was hit and how fast, and says it tumbled if |pitch| went past ``success.flip_pitch_deg``
  before the impact.
- After landing the obstacle says what the job still needs (walk on; stand on the top).
- On the 3D robot (``robot.model = "3d"``) a roll past ``success.max_abs_roll_in_flight_deg``
  between lift-off and the first touchdown fails the mission (the reason says roll), and a roll
  past ``success.flip_pitch_deg`` at any time is a roll-over. The summary says the model and
  the lateral figures (roll, final and largest y, the heading's error from the start's); the
  planar robot's are zeros (its log's y and roll are).

``Progress`` is the same verdict watched while the mission runs, so that a mission ends when its
job is done (the success criteria have held for ``success.hold_s``) or its failure is certain
(then ``mission.after_failure_s`` more, so the log shows the end).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from rhex_mj.control.pilot import Phase
from rhex_mj.physics.model import robot_mass
from rhex_mj.physics.touchdown import Touchdown

def first_contact_after(sim, t0: float | None) -> Touchdown | None:
    """The first touchdown record (``Simulation.touchdowns``: the physics step in which
    robot-world contact began) after ``t0`` (lift-off), or None."""
    if t0 is None:
        return None
    return sim.touchdown_after(t0)


def roll_failure(log, liftoff: float | None, touchdown_s: float | None, ok) -> str | None:
    """A reason in words if the body rolled past the in-flight limit (between lift-off and the
    first touchdown) or rolled over (past ``flip_pitch_deg``, at any time); None if not (always
    None for the planar robot, whose roll is 0)."""
    t, roll = log["t"], log["roll_deg"]
    if liftoff is not None:
        flying = (t >= liftoff) & (t <= (touchdown_s if touchdown_s is not None else math.inf))
        over = np.flatnonzero(flying & (np.abs(roll) > ok.max_abs_roll_in_flight_deg))
        if over.size:
            i = over[0]
            worst = float(np.abs(roll[flying]).max())
            return (f"rolled past the limit in flight: roll {roll[i]:+.0f} deg at t = {t[i]:.2f} s"
                    f" (limit {ok.max_abs_roll_in_flight_deg:g} deg; {worst:.0f} deg at worst)")
    over = np.flatnonzero(np.abs(roll) > ok.flip_pitch_deg)
    if over.size:
        i = over[0]
        return f"rolled over: roll reached {roll[i]:+.0f} deg at t = {t[i]:.2f} s"
    return None


def lateral_figures(log, model: str, roll_limit_air: tuple[float | None, float | None]) -> dict:
    """The summary's 3D fields (zeros for the planar robot, except its yaw hinge's heading)."""
    t, roll, y = log["t"], log["roll_deg"], log["y"]
    liftoff, touchdown = roll_limit_air
    flying = np.zeros_like(t, bool)
    if liftoff is not None:
        flying = (t >= liftoff) & (t <= (touchdown if touchdown is not None else math.inf))
    y0 = float(y[0])
    return {
        "model": model,
        "max_abs_roll_deg": float(np.abs(roll).max()),
        "max_abs_roll_in_flight_deg": float(np.abs(roll[flying]).max()) if flying.any() else None,
        "final_y_m": float(y[-1] - y0),
        "max_lateral_m": float(np.abs(y - y0).max()),
        "heading_error_deg": float(math.remainder(log["yaw_deg"][-1] - log["yaw_deg"][0], 360.0)),
    }


def _hit_what(contact: Touchdown) -> str:
    names = [n.replace("_", " ") for n in contact.others if n]
    return "the " + " and the ".join(dict.fromkeys(names)) if names else "the ground"


def phase_at(pilot, t: float) -> str:
    """The pilot's phase at time ``t`` (from the times it entered each phase first)."""
    now = Phase.STAND.label
    for label, start in sorted(pilot.phase_times.items(), key=lambda item: item[1]):
        if start <= t:
            now = label
    return now


def descent_start(pilot) -> float | None:
    return pilot.phase_times.get(Phase.DESCEND.label)


@dataclass
class Landing:
    """The first contact after lift-off and what kind it was."""

    contact: Touchdown
    crash: bool  # before the descent began: it hit something on the way
    x_m: float
    z_m: float


def landing_of(sim) -> Landing | None:
    pilot = sim.mission.pilot
    c = first_contact_after(sim, pilot.liftoff_t)
    if c is None:
        return None
    descend = descent_start(pilot)
    crash = descend is None or c.t_s < descend
    return Landing(c, crash, c.x_m, c.z_m)


def crash_reason(sim, landing: Landing, t, pitch, flip_deg: float) -> str:
    c, pilot = landing.contact, sim.mission.pilot
    before = (t >= pilot.liftoff_t) & (t <= c.t_s)
    what = _hit_what(c)
    speed = f"{c.speed_mps:.1f} m/s ({c.sink_speed_mps:.1f} m/s down)"
    where = f"t = {c.t_s:.2f} s, x = {landing.x_m:.2f} m, z = {landing.z_m:.2f} m"
    if before.any() and np.abs(pitch[before]).max() > flip_deg:
        i = np.flatnonzero(before & (np.abs(pitch) > flip_deg))
        worst = i[np.argmax(np.abs(pitch[i]))]
        return (f"crashed: it tumbled in the air (|pitch| past {flip_deg:g} deg from t = "
                f"{t[i[0]]:.2f} s, {pitch[worst]:+.0f} deg at worst) and hit {what} at "
                f"{speed}: {where}")
    return (f"crashed: hit {what} at {speed} while flying ({phase_at(pilot, c.t_s)}), "
            f"before the descent: {where}")


def verdict(ms, sim, log) -> tuple[str | None, Landing | None]:
    """(the failure reason or None, the landing) of a flown mission."""
    pilot, watch, ob, ok = ms.pilot, ms.watch, ms.obstacle, ms.spec.success
    t, x, z, pitch = log["t"], log["x"], log["z"], log["pitch_deg"]
    landing = landing_of(sim)

    reason = pilot.refusal
    if reason is None and ms.extras.get("model") == "3d":
        td = landing.contact.t_s if landing else None
        reason = roll_failure(log, pilot.liftoff_t, td, ok)
    reason = reason or pilot.failure
    if reason is None and watch.breach is not None:
        reason = watch.breach.reason
    if reason is None and landing is not None and landing.crash:
        reason = crash_reason(sim, landing, t, pitch, ok.flip_pitch_deg)
    flip = np.flatnonzero(np.abs(pitch) > ok.flip_pitch_deg)
    if reason is None and flip.size:
        reason = f"flipped over: pitch reached {pitch[flip[0]]:+.0f} deg at t = {t[flip[0]]:.2f} s"
    if reason is None and landing is None:
        reason = (f"never landed: still {pilot.phase.label} when the mission's time cap of "
                  f"{ms.time_cap_s:g} s ran out ({ms.time_cap_source}; z = {z[-1]:.1f} m)")
    if reason is None:
        c = landing.contact
        if abs(c.pitch_deg) >= ok.max_abs_pitch_deg:
            reason = f"not upright at touchdown: pitch {c.pitch_deg:+.0f} deg (limit {ok.max_abs_pitch_deg:g})"
        elif c.sink_speed_mps > ok.max_touchdown_speed_mps:
            reason = (f"hard landing: {c.sink_speed_mps:.1f} m/s at first contact "
                      f"(limit {ok.max_touchdown_speed_mps:g} m/s)")
    if reason is None:
        reason = ob.landing_failure(landing.x_m, landing.z_m - ms.airframe.reach_m, ok)
    after = t >= landing.contact.t_s if landing else np.zeros_like(t, bool)
    if reason is None and after.any() and np.abs(pitch[after]).max() >= ok.max_abs_pitch_deg:
        i = np.flatnonzero(after & (np.abs(pitch) >= ok.max_abs_pitch_deg))[0]
        reason = f"tipped after landing: pitch {pitch[i]:+.0f} deg at t = {t[i]:.2f} s"
    if reason is None:
        reason = ob.job_failure(float(x[-1]), float(z[-1]), landing.x_m, pilot.phase.label, ok)
    if reason is None and pilot.battery.exhausted:
        reason = "the battery ran out"
    return reason, landing


def summary_of(ms, sim, log) -> dict:
    """The summary a user reads: success, the reason if not, and the flight's figures."""
    pilot, watch, ob = ms.pilot, ms.watch, ms.obstacle
    reason, landing = verdict(ms, sim, log)
    t, x, z, pitch = log["t"], log["x"], log["z"], log["pitch_deg"]
    td = landing.contact if landing else None
    liftoff = pilot.liftoff_t
    flying = (t >= liftoff) & (t <= td.t_s) if (liftoff is not None and td) else (
        t >= liftoff if liftoff is not None else np.zeros_like(t, bool))
    x_lift = float(np.interp(liftoff, t, x)) if liftoff is not None else None
    return {
        "mission": ms.kind,
        "success": reason is None,
        "failure_reason": reason,
        "sim_time_s": round(sim.time, 6),
        "steps": sim.step,
        "time_cap_s": ms.time_cap_s,
        "design_option": ms.design.option,
        "design_battery": ms.design.battery,
        "design_fits": ms.design_fits,
        "design_fit_reasons": list(ms.design_fit_reasons),
        "mass_kg": robot_mass(sim.model, sim.index),  # as flown: a disturbance may change it
        "thrust_to_weight": ms.airframe.thrust_to_weight,
        "takeoff_time_s": liftoff,
        "landing_time_s": td.t_s if td else None,
        "airborne_s": (td.t_s - liftoff) if (td and liftoff is not None) else None,
        "max_height_m": float(z.max()),
        "flight_distance_m": (landing.x_m - x_lift) if (landing and x_lift is not None) else None,
        "final_x_m": float(x[-1]),
        "final_z_m": float(z[-1]),
        "min_clearance_m": watch.min_clearance if math.isfinite(watch.min_clearance) else None,
        "touchdown_speed_mps": td.sink_speed_mps if td else None,
        "touchdown_impact_speed_mps": td.speed_mps if td else None,
        "touchdown_pitch_deg": td.pitch_deg if td else None,
        "touchdown_x_m": landing.x_m if landing else None,
        "crashed": bool(landing.crash) if landing else False,
        "max_abs_pitch_deg": float(np.abs(pitch).max()),
        "max_abs_yaw_deg": float(np.abs(log["yaw_deg"]).max()),
        "distance_m": float(x[-1] - x[0]),
        "max_abs_pitch_in_flight_deg": float(np.abs(pitch[flying]).max()) if flying.any() else None,
        "max_leg_speed_rad_s": pilot.max_leg_speed,
        "battery_used_fraction": pilot.battery.used - ms.spec.battery.used_fraction,
        "endurance_s": ms.endurance_s,
        "endurance_source": ms.endurance_source,
        "final_phase": pilot.phase.label,
        **ob.summary(),
        **lateral_figures(log, ms.extras.get("model", "planar"),
                          (liftoff, td.t_s if td else None)),
    }


@dataclass
class Progress:
    """The verdict watched while the mission runs (at the run loop's chunks): when to stop.

    ``end_s`` is None while the outcome is open; else the time the run should end: the moment
    the job's criteria began to hold plus ``success.hold_s``, or the moment the failure became
    certain plus ``mission.after_failure_s`` (a robot whose fans stopped in the air: once it is
    down, too)."""

    ms: object
    met_since: float | None = None
    failed_at: float | None = None
    flipped_at: float | None = None
    rolled_at: float | None = None  # 3D: past the in-flight roll limit, or rolled over
    end_s: float | None = None
    why: str = field(default="")

    def update(self, sim) -> float | None:
        ms, pilot = self.ms, self.ms.pilot
        ok, after = ms.spec.success, ms.spec.mission.after_failure_s
        t = sim.time
        pitch = math.degrees(sim.pitch)
        if self.flipped_at is None and abs(pitch) > ok.flip_pitch_deg:
            self.flipped_at = t
        phase = pilot.phase
        certain = None
        if phase == Phase.REFUSED and pilot.done_at is not None:
            certain = pilot.done_at
        elif phase == Phase.FAILED and pilot.done_at is not None:
            if sim.in_contact():  # down (a robot without thrust falls till it lands)
                certain = pilot.done_at
        if ms.watch.breach is not None:
            certain = _earliest(certain, ms.watch.breach.t_s)
        c = first_contact_after(sim, pilot.liftoff_t)
        roll = getattr(sim, "roll", None)
        if roll is not None and self.rolled_at is None:
            limit = (ok.max_abs_roll_in_flight_deg if pilot.liftoff_t is not None and c is None
                     else ok.flip_pitch_deg)
            if abs(math.degrees(roll)) > limit:
                self.rolled_at = t
        if self.flipped_at is not None:
            certain = _earliest(certain, self.flipped_at)
        if self.rolled_at is not None:
            certain = _earliest(certain, self.rolled_at)
        if c is not None:
            x_td, z_td = c.x_m, c.z_m
            descend = descent_start(pilot)
            if descend is None or c.t_s < descend:
                certain = _earliest(certain, c.t_s)  # crashed
            elif (abs(c.pitch_deg) >= ok.max_abs_pitch_deg
                  or c.sink_speed_mps > ok.max_touchdown_speed_mps
                  or ms.obstacle.landing_failure(x_td, z_td - ms.airframe.reach_m, ok) is not None):
                certain = _earliest(certain, c.t_s)  # a hard, tilted or misplaced landing
            elif abs(pitch) >= ok.max_abs_pitch_deg:
                certain = _earliest(certain, t)  # tipped after landing
        if certain is not None:
            self.failed_at = certain
            self.end_s = certain + after
            self.why = "failure"
            return self.end_s
        if c is not None and phase in (Phase.WALK, Phase.STAND) and pilot.done_at is not None:
            pos = sim.body_pos()
            job = ms.obstacle.job_failure(float(pos[0]), float(pos[2]), x_td, phase.label, ok)
            if job is None:
                self.met_since = t if self.met_since is None else self.met_since
                self.end_s = self.met_since + ok.hold_s
                self.why = "done"
                return self.end_s
            self.met_since = None
        self.end_s = None
        return None


def _earliest(a: float | None, b: float) -> float:
    return b if a is None else min(a, b)

