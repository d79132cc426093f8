"""
Pictures of the reachable domain R(M*) like the paper's Fig. 4 and Fig. 5.

Pure matplotlib (a Figure without pyplot, so no display is needed) on top of
:mod:`domain`; no ROS.
"""

from matplotlib import colormaps
from matplotlib.collections import PolyCollection
from matplotlib.figure import Figure
import numpy as np

from twolink_reach_ros.core.batch import attainable_boundary, time_ratio_grid
from twolink_reach_ros.core.domain import boundary, paper_points, phi0_endpoints, REGION_NAMES

#: Which equations of the paper bound R(M*) where a given limit is active.
BOUNDARY_EQUATIONS = {
    (1, 0, 0): '(4.14)', (1, 1, 0): '(4.17)',
    (2, 0, 1): '(4.25)', (2, 0, -1): '(4.26)', (2, 1, 0): '(4.27)',
}


def boundary_pieces(parameters, count=4096):
    """
    Split the boundary of R(M*) into the labelled curves of Fig. 4 / Fig. 5.

    A piece is a maximal run of boundary points in the upper half-plane side
    of the central symmetry (alpha = 0) with one region and one active limit;
    Phi2 pieces where a1 is active are split by the sign of phi1, as (4.25)
    and (4.26).
    Pieces are numbered (1), (2), (3) ... in the order Phi1 then Phi2 (phi1
    > 0 first), as in the paper; their mirror images get the primes.
    Returns a list of dicts: label, region, limit (0: a1, 1: a2), side (the
    sign of phi1 on an a1 piece of Phi2, else 0), points.
    """
    angles, points, active, region = boundary(parameters, count)
    # alpha = 0 half: psi > 0 in Phi1, phi2 > 0 in Phi2 (the reflection of the rest)
    psi = parameters.J * points[:, 0] + parameters.I2 * points[:, 1]
    alpha0 = np.where(region == 1, psi > 0, points[:, 1] > 0)
    # (4.25) and (4.26) are the a1 boundaries of Phi2 on either side of phi1 = 0
    side = np.where((region == 2) & (active == 0), np.sign(points[:, 0]), 0)
    keys = list(zip(region.tolist(), active.tolist(), side.tolist(), alpha0.tolist()))
    runs = []
    start = 0
    for i in range(1, len(keys) + 1):
        if i == len(keys) or keys[i] != keys[start]:
            runs.append((keys[start], start, i))
            start = i
    # join the run that wraps around the angle -pi / pi
    if len(runs) > 1 and runs[0][0] == runs[-1][0]:
        key, s, _ = runs.pop()
        runs[0] = (key, s - len(keys), runs[0][2])
    pieces = []
    for (reg, limit, sgn, first_half), lo, hi in runs:
        if reg == 0 or not first_half:
            continue
        idx = np.arange(lo - 1, hi + 1) % len(keys)   # include the corners
        pieces.append({'region': reg, 'limit': limit, 'side': int(sgn),
                       'points': points[idx]})
    pieces.sort(key=lambda piece: (piece['region'], -piece['side']))
    for number, piece in enumerate(pieces, start=1):
        piece['label'] = f'({number})'
    return pieces


def fill_region(ax, points, **style):
    """
    Fill the closed curve ``points`` (n x 2) on ``ax``; ``style`` as for ``ax.fill``.

    A PolyCollection rather than ``ax.fill``: the axes' limits are set by
    :func:`configuration_axes`, and ``ax.fill`` would go through the outline's
    thousands of vertices one by one in Python to widen them (0.1 s a picture).
    """
    ax.add_collection(PolyCollection([points], **style), autolim=False)


def configuration_axes(ax, extent, title, fontsize=None):
    """Frame a picture of the displacement plane: limits, axes, labels, title."""
    ax.set_xlim(-extent[0], extent[0])
    ax.set_ylim(-extent[1], extent[1])
    ax.axhline(0, color='0.6', lw=0.6)
    ax.axvline(0, color='0.6', lw=0.6)
    ax.set_xlabel('$\\varphi_1^T - \\varphi_1^0$ [rad]')
    ax.set_ylabel('$\\varphi_2^T - \\varphi_2^0$ [rad]')
    ax.set_title(title, fontsize=fontsize)


def draw_domain(parameters, out, goals=(), title=None, dpi=130, velocity_limited=True,
                grid=90):
    """
    Draw R(M*) on the (phi1^T, phi2^T) plane and save it to ``out`` (PNG).

    ``goals`` is a list of (label, (phi1, phi2), reachable) to mark. With
    ``velocity_limited`` the picture also shows the set where the
    unconstrained minimum time T* is attainable within the velocity limits
    and, outside it, a colour map of T_v / T* on a ``grid`` x ``grid`` mesh.
    """
    p = parameters
    _, points, _, _ = boundary(p, 4096)
    fig = Figure(figsize=(8.8, 6.4) if velocity_limited else (8.0, 6.4))
    ax = fig.subplots()
    extent = 1.25 * np.abs(points).max(axis=0)
    if velocity_limited:
        _, attainable = attainable_boundary(p, iterations=24)    # 6e-8 of the radius
        extent = np.maximum(extent, 1.15 * np.abs(attainable).max(axis=0))
    for _, goal, _ in goals:
        extent = np.maximum(extent, 1.1 * np.abs(np.asarray(goal, dtype=float)))
    if velocity_limited:
        xs = np.linspace(-extent[0], extent[0], grid)
        ys = np.linspace(-extent[1], extent[1], grid)
        ratio = time_ratio_grid(p, xs, ys)
        shown = np.ma.masked_where(ratio <= 1.0 + 1e-9, ratio)
        mesh = ax.pcolormesh(xs, ys, shown, cmap='magma_r', shading='nearest',
                             vmin=1.0, alpha=0.85)
        fig.colorbar(mesh, ax=ax, label='$T_v / T^*$ (velocity-limited / unconstrained)')
        fill_region(ax, attainable, facecolor='#c7e9c0', lw=1.0, edgecolor='#41ab5d',
                    label='$T^*$ attainable within the limits')
    fill_region(ax, points, facecolor='#9ecae1', alpha=0.9 if velocity_limited else 0.6,
                lw=0, label='$R(M^*)$')
    colours = colormaps['tab10'].colors
    for n, piece in enumerate(boundary_pieces(p)):
        key = (piece['region'], piece['limit'], piece['side'])
        equation = BOUNDARY_EQUATIONS.get(key, '') if p.M > 1.0 else ''
        limit = '$|\\dot\\varphi_1| = a_1$' if piece['limit'] == 0 else \
            '$|\\dot\\varphi_2| = a_2$'
        colour = colours[n % len(colours)]
        for sign, prime in ((1.0, ''), (-1.0, "'")):
            xy = sign * piece['points']
            ax.plot(xy[:, 0], xy[:, 1], color=colour, lw=2.0,
                    label=(f'{piece["label"]} {REGION_NAMES[piece["region"]]}: '
                           f'{limit} {equation}') if sign > 0 else None)
            mid = xy[len(xy) // 2]
            ax.annotate(piece['label'] + prime, mid, textcoords='offset points',
                        xytext=(6, 6), color=colour, fontsize=11, weight='bold')
    # The half-lines Phi0 (3.8), dashed across the picture.
    slopes = [('$\\Phi_0^{(\\alpha,1)}$', -p.J / (p.I2 * (p.M + 1.0)))]
    if p.M > 1.0:
        slopes.insert(0, ('$\\Phi_0^{(\\alpha,0)}$', p.J / (p.I2 * (p.M - 1.0))))
    for name, slope in slopes:
        x = min(extent[0], extent[1] / abs(slope))
        ax.plot([-x, x], [-slope * x, slope * x], ls='--', color='0.35', lw=1.0)
        ax.annotate(name, (0.9 * x, 0.9 * slope * x), color='0.25', fontsize=10)
    if p.M > 1.0:
        ends = phi0_endpoints(p)
        for name, point in ends.values():
            for sign, prime in ((1.0, ''), (-1.0, "'")):
                xy = (sign * point[0], sign * point[1])
                ax.plot(*xy, 'o', color='k', ms=5)
                ax.annotate(name + prime, xy, textcoords='offset points', xytext=(-14, 6),
                            fontsize=11)
        unused = sorted(set(paper_points(p)) - {name for name, _ in ends.values()})
        if unused:
            ax.plot([], [], ' ', label=f'({", ".join(unused)} not on R: other limit first)')
    for label, (x, y), reachable in goals:
        ax.plot(x, y, marker='*', ms=13, ls='none',
                color='#2ca02c' if reachable else '#d62728', mec='k')
        ax.annotate(label, (x, y), textcoords='offset points', xytext=(7, -12), fontsize=9)
    configuration_axes(ax, extent, title or 'Reachable domain $R(M^*)$ of the relay controls')
    text = '\n'.join([
        f'L = {p.link_length:g} m, m2 = {p.link2_mass:g} kg',
        f'I1 = {p.inertia1:.4g}, I2 = {p.inertia2:.4g} kg m²',
        f'M1⁰ = {p.max_torque1:g}, M2⁰ = {p.max_torque2:g} N m',
        f'a1 = {p.max_velocity1:.4g}, a2 = {p.max_velocity2:.4g} rad/s',
        f'dimensionless a1 = {p.a1:.4g}, a2 = {p.a2:.4g}',
    ])
    ax.plot([], [], ' ', label=text)
    ax.legend(loc='upper left', fontsize=7.5, framealpha=0.9)
    ax.grid(True, alpha=0.25)
    fig.tight_layout()
    fig.savefig(out, dpi=dpi)
    return out


def draw_motion(relay_plan, velocity_limited_plan, out, dpi=120):
    """
    Draw one motion against time and save it to ``out`` (PNG).

    Three rows (torques, velocities with their limits, positions) for the
    paper's relay plan and the velocity-limited plan side by side.
    """
    return draw_plans([(relay_plan, 'relay (paper)'),
                       (velocity_limited_plan, 'velocity-limited')], out, dpi)


def draw_plans(plans, out, dpi=120):
    """
    Draw motions against time side by side and save them to ``out`` (PNG).

    ``plans`` is a list of (plan, title); each plan has ``parameters``,
    ``motion`` and ``T``. Three rows: torques, velocities with their
    limits, positions.
    """
    p = plans[0][0].parameters
    fig = Figure(figsize=(5.5 * len(plans), 8.0))
    axes = fig.subplots(3, len(plans), sharex='col', squeeze=False)
    limits = (p.max_velocity1, p.max_velocity2)
    for column, (plan, name) in enumerate(plans):
        motion = plan.motion
        t = np.union1d(np.linspace(0.0, motion.T, 600), np.asarray(motion.times))
        positions, velocities, _ = motion.sample(t)
        torque, velocity, position = axes[:, column]
        bounds = np.asarray(motion.times)
        for joint, colour in ((0, '#1f77b4'), (1, '#d62728')):
            values = [m[joint] for m in motion.torques] or [0.0]
            torque.step(bounds, list(values) + [values[-1]], where='post', color=colour,
                        label=f'$M_{joint + 1}$')
            velocity.plot(t, velocities[:, joint], color=colour,
                          label=f'$\\dot\\varphi_{joint + 1}$')
            for sign in (1, -1):
                velocity.axhline(sign * limits[joint], color=colour, ls=':', lw=1.0)
            position.plot(t, positions[:, joint], color=colour,
                          label=f'$\\varphi_{joint + 1}$')
        torque.set_title(f'{name}: T = {plan.T:.4g} s')
        torque.set_ylabel('torque [N m]')
        velocity.set_ylabel('velocity [rad/s]')
        position.set_ylabel('position [rad]')
        position.set_xlabel('time [s]')
        for ax in (torque, velocity, position):
            ax.grid(True, alpha=0.3)
            ax.legend(loc='best', fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=dpi)
    return out
