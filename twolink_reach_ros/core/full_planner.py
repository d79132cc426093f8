"""
Minimum-time plans of the full model (link 2 not balanced), from rest or a moving start (no ROS).

Work in progress: the candidate sequences from the balanced plan and the driver.
"""

import math
from typing import List, Sequence, Tuple

from twolink_reach_ros.core.full_model import Planner
from twolink_reach_ros.core.motion import Motion
from twolink_reach_ros.core.params import ArmParameters
from twolink_reach_ros.core.planner import plan_goal
from twolink_reach_ros.core.moving_start import plan_stop

#: One arc: (code of M1, code of M2, duration, M1 if free, M2 if free), dimensionless (2.6).
Arc = List[float]


def segments_of(arm: ArmParameters, motion: Motion) -> List[Arc]:
    """
    Return the arcs of a balanced plan's motion, each joint coded (full_model's codes).

    A torque at its bound is a bang (+-1); else a velocity at its limit at both
    ends of the segment is held (+-2); else the torque is free (0, its value).
    """
    tau = arm.time_scale
    unit = arm.max_torque2
    arcs: List[Arc] = []
    for i, (m1, m2) in enumerate(motion.torques):
        h = (motion.times[i + 1] - motion.times[i]) / tau
        if h <= 0.0:
            continue
        va, vb = motion.velocities[i], motion.velocities[i + 1]
        codes = []
        values = []
        for m, bound, limit, j in ((m1, arm.max_torque1, arm.max_velocity1, 0),
                                   (m2, arm.max_torque2, arm.max_velocity2, 1)):
            if abs(abs(m) - bound) <= 1e-9 * bound:
                codes.append(1 if m > 0 else -1)
                values.append(0.0)
            elif (abs(abs(va[j]) - limit) <= 1e-9 * limit
                  and abs(va[j] - vb[j]) <= 1e-9 * limit):
                codes.append(2 if va[j] > 0 else -2)
                values.append(0.0)
            else:
                codes.append(0)
                values.append(m / unit)
        arc = [codes[0], codes[1], h, values[0], values[1]]
        if arcs and arcs[-1][:2] == arc[:2] and 0 not in arc[:2]:
            arcs[-1][2] += h
        else:
            arcs.append(arc)
    return arcs


def _cut(arcs: List[Arc], t: float) -> List[Arc]:
    """Split the arc that holds time t (from the start) at t; return the new list."""
    out: List[Arc] = []
    start = 0.0
    for arc in arcs:
        end = start + arc[2]
        if start < t < end and min(t - start, end - t) > 1e-13 * (1.0 + end):
            first = list(arc)
            first[2] = t - start
            second = list(arc)
            second[2] = end - t
            out += [first, second]
        else:
            out.append(list(arc))
        start = end
    return out


def bang_bang(arcs: List[Arc], joint: int, bound: float, sign: float,
              moment: bool) -> List[Arc]:
    """
    Replace each run of free torques of ``joint`` by bangs with its impulse (and moment).

    With ``moment`` (the run must also leave the same displacement): + - +
    times ``sign`` with two switchings where they exist, else - + -; without
    (a stop: only the velocity counts) one switching. A run that cannot be
    matched keeps its free torques.
    """
    out = [list(a) for a in arcs]
    index = 0
    while index < len(out):
        if out[index][joint] != 0:
            index += 1
            continue
        begin = index
        while index < len(out) and out[index][joint] == 0:
            index += 1
        t0 = sum(a[2] for a in out[:begin])
        h = sum(a[2] for a in out[begin:index])
        t1 = t0 + h
        impulse = 0.0
        first_moment = 0.0
        start = t0
        for a in out[begin:index]:
            end = start + a[2]
            u = a[3 + joint]
            impulse += u * a[2]
            first_moment += u * ((t1 - start) ** 2 - (t1 - end) ** 2) / 2.0
            start = end
        switches = _switches(h, impulse, first_moment, bound, sign, moment)
        if switches is None:
            switches = _switches(h, impulse, first_moment, bound, -sign, moment)
            if switches is None:
                continue
        signs, times = switches
        cut = list(out)
        for t in times:
            cut = _cut(cut, t0 + t)
        # set the codes of the run's pieces
        rebuilt: List[Arc] = []
        start = 0.0
        for a in cut:
            end = start + a[2]
            middle = 0.5 * (start + end) - t0
            if t0 - 1e-15 <= 0.5 * (start + end) <= t1 + 1e-15 and a[joint] == 0:
                piece = sum(1 for t in times if t < middle)
                a = list(a)
                a[joint] = int(signs[piece])
                a[3 + joint] = 0.0
            rebuilt.append(a)
            start = end
        out = rebuilt
        index = 0
    merged: List[Arc] = []
    for a in out:
        if merged and merged[-1][:2] == a[:2] and 0 not in a[:2]:
            merged[-1][2] += a[2]
        else:
            merged.append(a)
    return merged


def _switches(h: float, impulse: float, moment: float, bound: float, sign: float,
              with_moment: bool):
    """The switching times (from the run's start) of a bang-bang run, or None."""
    if h <= 0.0:
        return None
    s = sign * bound
    if not with_moment:
        ta = 0.5 * (h + impulse / s)
        if -1e-12 * h <= ta <= h * (1.0 + 1e-12):
            return (sign, -sign), [min(max(ta, 0.0), h)]
        return None
    w = 0.5 * (h - impulse / s)                   # the middle, opposite piece
    if not -1e-12 * h <= w <= h * (1.0 + 1e-12):
        return None
    w = min(max(w, 0.0), h)
    if w <= 1e-14 * h:
        return (sign,), []
    a = (0.5 * h * h + w * w - moment / s) / (2.0 * w)   # t1 - ta
    b = a - w                                             # t1 - tb
    if not (-1e-12 * h <= b and a <= h * (1.0 + 1e-12)):
        return None
    ta = min(max(h - a, 0.0), h)
    tb = min(max(h - b, 0.0), h)
    return (sign, -sign, sign), [ta, tb]


def candidates(arm: ArmParameters, start: Sequence[float], velocity: Sequence[float],
               target: Sequence[float], stop: bool) -> List[List[Arc]]:
    """The candidate sequences: the balanced plan's, its free torques as bangs of either sign."""
    found: List[List[Arc]] = []
    if stop:
        motions = [plan_stop(arm, start, velocity).motion]
    elif velocity[0] == 0.0 and velocity[1] == 0.0:
        motions = [plan_goal(arm, start, target, gamma).motion for gamma in (0, 1)]
    else:
        motions = [plan_goal(arm, start, target, 0, start_velocity=velocity).motion]
    for motion in motions:
        arcs = segments_of(arm, motion)
        free = any(a[0] == 0 or a[1] == 0 for a in arcs)
        if not free:
            found.append(arcs)
            continue
        for sign in (1.0, -1.0):
            cand = arcs
            for joint, bound in ((0, arm.M), (1, 1.0)):
                cand = bang_bang(cand, joint, bound, sign, not stop)
            found.append(cand)
    unique: List[List[Arc]] = []
    for c in found:
        if c not in unique:
            unique.append(c)
    return unique


def solve(arm: ArmParameters, k: float, start: Sequence[float], velocity: Sequence[float],
          target: Sequence[float], stop: bool = False, rounds: int = 40,
          trace: bool = False) -> Tuple[int, float, list, list]:
    """Solve from each candidate; return (status, T, arcs, per-candidate results)."""
    tau = arm.time_scale
    x0 = [float(start[0]), float(start[1]), velocity[0] * tau, velocity[1] * tau]
    planner = Planner(arm.J, arm.I2, arm.M, arm.a1, arm.a2, k)
    planner.trace = trace
    results = []
    best = None
    for cand in candidates(arm, start, velocity, target, stop):
        planner.set_problem(x0, (float(target[0]), float(target[1])), stop)
        planner.set_arcs([int(a[0]) for a in cand], [int(a[1]) for a in cand],
                         [a[2] for a in cand], [a[3] for a in cand], [a[4] for a in cand])
        status = planner.solve(rounds, 1e-11, 1e-7)
        results.append((status, planner.T, planner.arcs(), planner.iterations,
                        planner.passes))
        if status <= 1 and (best is None or (status, planner.T) < (best[0], best[1])):
            best = (status, planner.T, planner.arcs())
    if best is None:
        return 3, math.nan, [], results
    return best[0], best[1], best[2], results
