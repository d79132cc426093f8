"""
Pictures of the reachable domain R(M*) like the paper's Fig. 4 and Fig. 5.

Pure matplotlib (a Figure without pyplot, so no display is needed) on top of
:mod:`domain`; no ROS.
"""

from __future__ import annotations

import os
from typing import Any, Literal, Mapping, NotRequired, Protocol, Sequence, TypedDict

from matplotlib import colormaps
from matplotlib.axes import Axes
from matplotlib.backend_bases import RendererBase
from matplotlib.collections import PolyCollection
from matplotlib.figure import Figure
from matplotlib.text import Annotation
from matplotlib.transforms import Bbox
from matplotlib.typing import ColorType
import numpy as np
import numpy.typing as npt

from twolink_reach_ros.core.batch import attainable_boundary, time_ratio_grid
from twolink_reach_ros.core.domain import boundary, phi0_endpoints
from twolink_reach_ros.core.motion import Motion
from twolink_reach_ros.core.params import Arm
from twolink_reach_ros.core.relay import REGION_NAMES

FloatArray = npt.NDArray[np.float64]
#: Where a label may go: (anchor in data coordinates, offset in points, ha, va).
Candidate = tuple[tuple[float, float], tuple[float, float], Literal['left', 'center', 'right'],
                  Literal['bottom', 'center', 'top']]
#: A goal to mark on R(M*): (label, displacement (phi1, phi2), reachable).
Goal = tuple[str, Sequence[float], bool]

#: Which equations of the paper bound R(M*) where a given limit is active.
BOUNDARY_EQUATIONS = {
    (1, 0, 0): '(4.14)', (1, 1, 0): '(4.17)',
    (2, 0, 1): '(4.25)', (2, 0, -1): '(4.26)', (2, 1, 0): '(4.27)',
}


class BoundaryPiece(TypedDict):
    """One labelled curve of the boundary of R(M*) (see :func:`boundary_pieces`)."""

    region: int
    limit: int
    side: int
    points: FloatArray
    label: NotRequired[str]         # set once the pieces are in order
    colour: NotRequired[ColorType]  # the colour domain_figure draws it in


class Plan(Protocol):
    """What :func:`draw_plans` draws of a plan: its arm, its motion and its duration."""

    @property
    def parameters(self) -> Arm:
        """The arm (its velocity limits are drawn)."""

    @property
    def motion(self) -> Motion:
        """The motion against time."""

    @property
    def T(self) -> float:
        """The duration (s)."""


def boundary_pieces(parameters: Arm, count: int = 4096) -> list[BoundaryPiece]:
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
    pieces: list[BoundaryPiece] = []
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


def fill_region(ax: Axes, points: FloatArray, **style: Any) -> None:
    """
    Fill the closed curve ``points`` (n x 2) on ``ax``; ``style`` as for ``ax.fill``.

    A PolyCollection rather than ``ax.fill``: the axes' limits are set by
    :func:`configuration_axes`, and ``ax.fill`` would go through the outline's
    thousands of vertices one by one in Python to widen them (0.1 s a picture).
    """
    ax.add_collection(PolyCollection([points], **style), autolim=False)


def configuration_axes(ax: Axes, extent: Sequence[float] | FloatArray, title: str,
                       fontsize: float | None = None) -> None:
    """Frame a picture of the displacement plane: limits, axes, labels, title."""
    ax.set_xlim(-extent[0], extent[0])
    ax.set_ylim(-extent[1], extent[1])
    ax.axhline(0, color='0.6', lw=0.6)
    ax.axvline(0, color='0.6', lw=0.6)
    ax.set_xlabel('$\\varphi_1^T - \\varphi_1^0$ [rad]')
    ax.set_ylabel('$\\varphi_2^T - \\varphi_2^0$ [rad] (link 2, absolute)')
    ax.set_title(title, fontsize=fontsize)


class _Labels:
    """
    Places text labels where they hide nothing: no marker, no other label, not off the axes.

    Each label has candidate places (an anchor in data coordinates and an
    offset in points); the first that overlaps no obstacle and lies inside
    the axes is taken, else the one that overlaps least. Obstacles are the
    markers (with a margin, so that a label stays clear of the markers it
    does not name), the legend and every label placed before.
    """

    def __init__(self, ax: Axes, renderer: RendererBase) -> None:
        self.ax = ax
        self.renderer = renderer
        #: (box (x0, y0, x1, y1) in display coordinates, its owner, its margin)
        self.obstacles: list[tuple[tuple[float, float, float, float], object, float]] = []
        self.frame = ax.get_window_extent(renderer)

    def marker(self, xy: Sequence[float], size_points: float, owner: object = None,
               margin: float = 6.0) -> None:
        """Add a marker of ``size_points`` at ``xy`` (data), named ``owner``, as an obstacle."""
        x, y = self.ax.transData.transform(xy)
        half = 0.5 * size_points * self.ax.figure.dpi / 72.0
        self.obstacles.append(((x - half, y - half, x + half, y + half), owner, margin))

    def curve(self, points: FloatArray, count: int = 60) -> None:
        """Add ``count`` points along a line (n x 2, data) as small obstacles: no label on it."""
        for x, y in self.ax.transData.transform(points[np.linspace(0, len(points) - 1, count)
                                                       .astype(int)]):
            self.obstacles.append(((x - 1.0, y - 1.0, x + 1.0, y + 1.0), 'curve', 0.0))

    def box(self, bbox: Bbox) -> None:
        self.obstacles.append(((bbox.x0, bbox.y0, bbox.x1, bbox.y1), None, 0.0))

    def _cost(self, box: tuple[float, float, float, float], owner: object) -> float:
        x0, y0, x1, y1 = box
        cost = 0.0
        for (b0, c0, b1, c1), other, margin in self.obstacles:
            if owner is not None and other == owner:
                continue
            cost += (max(0.0, min(x1, b1 + margin) - max(x0, b0 - margin))
                     * max(0.0, min(y1, c1 + margin) - max(y0, c0 - margin)))
        f = self.frame
        outside = (max(0.0, f.x0 - x0) + max(0.0, x1 - f.x1) + max(0.0, f.y0 - y0)
                   + max(0.0, y1 - f.y1))
        return cost + 1e4 * outside

    def place(self, text: str, candidates: Sequence[Candidate], owner: object = None,
              **style: Any) -> Annotation:
        """
        Add ``text`` at the best of ``candidates`` [(anchor, (dx, dy) points, ha, va)].

        The marker of ``owner`` (the one the label names) is no obstacle to it.
        The label is laid out once: its box at each candidate follows from its
        size, the anchor, the offset and the alignment.
        """
        anchor, offset, ha, va = candidates[0]
        label = self.ax.annotate(text, anchor, xytext=offset, textcoords='offset points',
                                 ha=ha, va=va, **style)
        text_box = label.get_window_extent(self.renderer)
        patch = label.get_bbox_patch()
        outer = text_box
        if patch is not None:
            label.update_bbox_position_size(self.renderer)
            outer = patch.get_window_extent(self.renderer)
        # the box around the text's own extent: the margins of a bbox patch, if any
        left, right = text_box.x0 - outer.x0 + 1.0, outer.x1 - text_box.x1 + 1.0
        below, above = text_box.y0 - outer.y0 + 1.0, outer.y1 - text_box.y1 + 1.0
        width, height = text_box.width, text_box.height
        scale = self.ax.figure.dpi / 72.0
        best = None
        for anchor, offset, ha, va in candidates:
            x, y = self.ax.transData.transform(anchor)
            x += offset[0] * scale
            y += offset[1] * scale
            x0 = x - {'left': 0.0, 'center': 0.5, 'right': 1.0}[ha] * width
            y0 = y - {'bottom': 0.0, 'center': 0.5, 'top': 1.0}[va] * height
            box = (x0 - left, y0 - below, x0 + width + right, y0 + height + above)
            cost = self._cost(box, owner)
            if best is None or cost < best[0]:
                best = (cost, (anchor, offset, ha, va), box)
            if cost == 0.0:
                break
        assert best is not None, 'a label has at least one candidate place'
        anchor, offset, ha, va = best[1]
        label.xy = anchor
        label.set_position(offset)
        label.set_horizontalalignment(ha)
        label.set_verticalalignment(va)
        self.obstacles.append((best[2], None, 0.0))
        return label


def _around(anchor: tuple[float, float], distance: float = 7) -> list[Candidate]:
    """Candidate places beside a point: right below first, then the other corners."""
    return [(anchor, (distance, -distance), 'left', 'top'),
            (anchor, (distance, distance), 'left', 'bottom'),
            (anchor, (-distance, distance), 'right', 'bottom'),
            (anchor, (-distance, -distance), 'right', 'top'),
            (anchor, (0, 2 * distance), 'center', 'bottom'),
            (anchor, (0, -2 * distance), 'center', 'top')]


def _along(ax: Axes, points: FloatArray,
           fractions: Sequence[float] = (0.5, 0.4, 0.6, 0.3, 0.7, 0.2, 0.8, 0.1, 0.9),
           distances: Sequence[float] = (9, 18)) -> list[Candidate]:
    """Candidate places beside a curve (n x 2, data), outward from the origin first."""
    display = ax.transData.transform(points)
    centre = ax.transData.transform((0.0, 0.0))
    candidates: list[Candidate] = []
    for distance in distances:
        for side in (1.0, -1.0):
            for fraction in fractions:
                i = min(int(fraction * (len(points) - 1)), len(points) - 1)
                out = display[i] - centre
                norm = float(np.hypot(*out)) or 1.0
                dx, dy = side * distance * out / norm
                candidates.append(((points[i, 0], points[i, 1]), (dx, dy), 'center', 'center'))
    return candidates


def arm_text(parameters: Arm) -> str:
    """Return the lines of a picture's legend that give the arm's parameters."""
    p = parameters
    return '\n'.join([
        f'L = {p.link_length:g} m, m2 = {p.link2_mass:g} kg',
        f'I1 = {p.inertia1:.4g}, I2 = {p.inertia2:.4g} kg m²',
        f'M1⁰ = {p.max_torque1:g}, M2⁰ = {p.max_torque2:g} N m',
        f'a1 = {p.max_velocity1:.4g}, a2 = {p.max_velocity2:.4g} rad/s',
        f'dimensionless a1 = {p.a1:.4g}, a2 = {p.a2:.4g}',
    ])


def domain_figure(parameters: Arm, goals: Sequence[Goal] = (), title: str | None = None,
                  dpi: float = 130, velocity_limited: bool = True, grid: int = 90) -> Figure:
    """
    Return the Figure of R(M*) on the (phi1^T, phi2^T) plane (see :func:`draw_domain`).

    Its labels are placed where they hide no marker, no other label and do
    not leave the axes (:class:`_Labels`).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    p = parameters
    _, points, _, _ = boundary(p, 4096)
    fig = Figure(figsize=(8.8, 6.4) if velocity_limited else (8.0, 6.4), dpi=dpi)
    canvas = FigureCanvasAgg(fig)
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
        # every cell coloured, 1 where T* is attainable: the green set lies on top, so no
        # cell is left blank (white) between it and the map
        ratio = np.maximum(time_ratio_grid(p, xs, ys), 1.0)
        mesh = ax.pcolormesh(xs, ys, ratio, cmap='magma_r', shading='nearest', vmin=1.0,
                             alpha=0.85)
        fig.colorbar(mesh, ax=ax, label='$T_v / T^*$ (velocity-limited / unconstrained)')
        fill_region(ax, attainable, facecolor='#c7e9c0', lw=1.0, edgecolor='#41ab5d',
                    label='$T^*$ attainable within the limits')
    fill_region(ax, points, facecolor='#9ecae1', alpha=0.9 if velocity_limited else 0.6,
                lw=0, label='$R(M^*)$')
    # tab10 is a ListedColormap (a tuple of colours), which Colormap's annotations do not say
    colours: Sequence[ColorType] = colormaps['tab10'].colors  # type: ignore[attr-defined]
    pieces = boundary_pieces(p)
    for n, piece in enumerate(pieces):
        key = (piece['region'], piece['limit'], piece['side'])
        equation = BOUNDARY_EQUATIONS.get(key, '') if p.M > 1.0 else ''
        limit = '$|\\dot\\varphi_1| = a_1$' if piece['limit'] == 0 else \
            '$|\\dot\\varphi_2| = a_2$'
        piece['colour'] = colours[n % len(colours)]
        for sign in (1.0, -1.0):
            curve = sign * piece['points']
            ax.plot(curve[:, 0], curve[:, 1], color=piece['colour'], lw=2.0,
                    label=(f'{piece["label"]} {REGION_NAMES[piece["region"]]}: '
                           f'{limit} {equation}') if sign > 0 else None)
    # The half-lines Phi0 (3.8), dashed across the picture.
    slopes = [('$\\Phi_0^{(\\alpha,1)}$', -p.J / (p.I2 * (p.M + 1.0)))]
    if p.M > 1.0:
        slopes.insert(0, ('$\\Phi_0^{(\\alpha,0)}$', p.J / (p.I2 * (p.M - 1.0))))
    for _, slope in slopes:
        x = min(extent[0], extent[1] / abs(slope))
        ax.plot([-x, x], [-slope * x, slope * x], ls='--', color='0.35', lw=1.0)
    marked: list[tuple[str, tuple[float, float]]] = []
    if p.M > 1.0:
        ends = phi0_endpoints(p)
        for name, point in ends.values():
            for sign, prime in ((1.0, ''), (-1.0, "'")):
                xy = (sign * point[0], sign * point[1])
                ax.plot(*xy, 'o', color='k', ms=5)
                marked.append((name + prime, xy))
        equations = ', '.join(sorted({'(4.6)' if name[0] in 'AB' else '(4.8)'
                                      for name, _ in marked}))
        ax.plot([], [], 'o', color='k', ms=5,
                label=f'{", ".join(name for name, _ in marked)}: where $R(M^*)$ ends on '
                      f'$\\Phi_0$ {equations}')
    for label, (x, y), reachable in goals:
        ax.plot(x, y, marker='*', ms=13, ls='none',
                color='#2ca02c' if reachable else '#d62728', mec='k')
    configuration_axes(ax, extent, title or 'Reachable domain $R(M^*)$ of the relay controls')
    ax.plot([], [], ' ', label=arm_text(p))
    legend = ax.legend(loc='upper left', fontsize=7.5, framealpha=0.9)
    ax.grid(True, alpha=0.25)
    fig.tight_layout()
    # labels last, where the layout has put everything else
    renderer = canvas.get_renderer()
    labels = _Labels(ax, renderer)
    labels.box(legend.get_window_extent(renderer))
    for label, (x, y), _ in goals:
        labels.marker((x, y), 13, owner=('goal', label), margin=20.0)
    for name, xy in marked:
        labels.marker(xy, 5, owner=('point', name))
    for piece in pieces:
        for sign in (1.0, -1.0):
            labels.curve(sign * piece['points'])
    for label, (x, y), _ in goals:
        labels.place(label, _around((x, y)) + _around((x, y), 16), owner=('goal', label),
                     fontsize=9)
    for name, xy in marked:
        labels.place(name, _around(xy, 5), owner=('point', name), fontsize=11)
    for piece in pieces:
        for sign, prime in ((1.0, ''), (-1.0, "'")):
            labels.place(piece['label'] + prime, _along(ax, sign * piece['points']),
                         color=piece['colour'], fontsize=11, weight='bold')
    for name, slope in slopes:
        x = min(extent[0], extent[1] / abs(slope))
        anchors = [(f * x, f * slope * x) for f in (0.85, 0.7, 0.55, -0.85, -0.7, -0.55)]
        labels.place(name, [(a, (0, 0), 'center', 'center') for a in anchors],
                     color='0.1', fontsize=10,
                     bbox={'boxstyle': 'round,pad=0.2', 'fc': 'white', 'ec': '0.5',
                           'alpha': 0.9})
    return fig


def draw_domain(parameters: Arm, out: str | os.PathLike[str], goals: Sequence[Goal] = (),
                title: str | None = None, dpi: float = 130, velocity_limited: bool = True,
                grid: int = 90) -> str | os.PathLike[str]:
    """
    Draw R(M*) on the (phi1^T, phi2^T) plane and save it to ``out`` (PNG).

    ``goals`` is a list of (label, (phi1, phi2), reachable) to mark. With
    ``velocity_limited`` the picture also shows the set where the
    unconstrained minimum time T* is attainable within the velocity limits
    and, outside it, a colour map of T_v / T* on a ``grid`` x ``grid`` mesh.
    Returns ``out``.
    """
    domain_figure(parameters, goals, title, dpi, velocity_limited, grid).savefig(out, dpi=dpi)
    return out


#: The cells of the R_d(M*) picture: (code, colour, legend) of each verdict of a target.
FULL_DOMAIN_CELLS = (
    (0, '#9ecae1', '$R_d(M^*)$: the relay keeps both velocity limits'),
    (1, '#fdd0a2', 'the relay breaks a velocity limit'),
    (2, '#969696', 'no relay found (Newton, with either coordinate critical)'),
)
#: Targets per axis of the R_d(M*) picture's grid, unless told.
FULL_DOMAIN_GRID = 41


def full_domain_codes(grid: Mapping[str, npt.NDArray[Any]]) -> npt.NDArray[np.int64]:
    """Return the cell codes of :data:`FULL_DOMAIN_CELLS` of a :func:`full_domain.domain_grid`."""
    return np.where(grid['in_domain'], 0, np.where(grid['exists'], 1, 2)).astype(np.int64)


def full_domain_extent(parameters: Arm, com_offset: float, extent: FloatArray,
                       count: int = FULL_DOMAIN_GRID, growths: int = 6,
                       start: Sequence[float] = (0.0, 0.0)) -> FloatArray:
    """
    Return half-widths (phi1, phi2) of a box that holds R_d(M*) as far as its edges tell.

    Displacements from ``start`` (the paper's angles). From ``extent``: while
    a target of ``count`` on an edge of the box is in R_d(M*), the box grows
    by half along that edge's axis (at most ``growths`` times).
    """
    from twolink_reach_ros.core.full_domain import domain_grid
    box = np.array(extent, dtype=float)
    line = np.linspace(-1.0, 1.0, count)
    for _ in range(growths):
        sides = domain_grid(parameters, com_offset, [-box[0], box[0]], line * box[1], start)
        ends = domain_grid(parameters, com_offset, line * box[0], [-box[1], box[1]], start)
        grow = np.array([sides['in_domain'].any(), ends['in_domain'].any()])
        if not grow.any():
            break
        box = np.where(grow, 1.5 * box, box)
    return box


def full_domain_figure(parameters: Arm, com_offset: float, grid: int = FULL_DOMAIN_GRID,
                       dpi: float = 110, start: Sequence[float] = (0.0, 0.0)) -> Figure:
    """
    Return the Figure of R(M*) beside R_d(M*), with link 2's centre of mass at ``com_offset``.

    Left, R(M*) of the paper's relay (link 2 balanced) with its exact
    boundary; right, on the same axes, the verdict of the full model's
    minimum-switching relay (:func:`full_domain.domain_grid`) from ``start``
    (the paper's angles: R_d(M*) depends on phi2 - phi1 there, R(M*) on
    nothing) at ``grid`` x ``grid`` targets, one cell each
    (:data:`FULL_DOMAIN_CELLS`), and R(M*)'s boundary for comparison. The
    box holds both domains (:func:`full_domain_extent`).
    """
    from matplotlib.artist import Artist
    from matplotlib.colors import ListedColormap
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch
    from twolink_reach_ros.core.full_domain import domain_grid
    p = parameters
    _, points, _, _ = boundary(p, 4096)
    extent = full_domain_extent(p, com_offset, 1.25 * np.abs(points).max(axis=0), grid,
                                start=start)
    xs = np.linspace(-extent[0], extent[0], grid)
    ys = np.linspace(-extent[1], extent[1], grid)
    codes = full_domain_codes(domain_grid(p, com_offset, xs.tolist(), ys.tolist(), start))
    fig = Figure(figsize=(12.0, 7.2), dpi=dpi)
    balanced, full = fig.subplots(1, 2, sharex=True, sharey=True)
    fill_region(balanced, points, facecolor='#9ecae1', lw=0)
    cmap = ListedColormap([colour for _, colour, _ in FULL_DOMAIN_CELLS])
    full.pcolormesh(xs, ys, codes, cmap=cmap, vmin=-0.5, vmax=len(FULL_DOMAIN_CELLS) - 0.5,
                    shading='nearest')
    closed = np.vstack([points, points[:1]])
    for ax in (balanced, full):
        ax.plot(closed[:, 0], closed[:, 1], color='k', lw=1.2,
                ls='-' if ax is balanced else '--')
    configuration_axes(balanced, extent, '$R(M^*)$: link 2 balanced (the paper),\n'
                       'from any start')
    angle = float(start[1]) - float(start[0])
    configuration_axes(full, extent, f'$R_d(M^*)$: centre of mass of link 2 at d = '
                       f'{com_offset:g} m,\nfrom $\\varphi_2^0 - \\varphi_1^0$ = {angle:g} rad '
                       f'({grid} x {grid} targets)')
    full.set_ylabel('')
    handles: list[Artist] = [
        Patch(facecolor='#9ecae1', label="$R(M^*)$: the paper's relay keeps both velocity "
              'limits'),
        Line2D([], [], color='k', lw=1.2, label='boundary of $R(M^*)$ (dashed on the right)')]
    handles += [Patch(facecolor=colour, label=label) for _, colour, label in FULL_DOMAIN_CELLS]
    handles.append(Patch(facecolor='none', edgecolor='none', label=arm_text(p)))
    fig.legend(handles=handles, loc='lower center', ncol=3, fontsize=8, framealpha=0.9)
    fig.suptitle('The minimum-switching relay within the velocity limits, from rest to rest: '
                 'the balanced and the full model')
    fig.tight_layout(rect=(0.0, 0.17, 1.0, 1.0))
    return fig


def draw_full_domain(parameters: Arm, com_offset: float, out: str | os.PathLike[str],
                     grid: int = FULL_DOMAIN_GRID, dpi: float = 110,
                     start: Sequence[float] = (0.0, 0.0)) -> str | os.PathLike[str]:
    """Draw R(M*) beside R_d(M*) (:func:`full_domain_figure`), save it to ``out``; return it."""
    full_domain_figure(parameters, com_offset, grid, dpi, start).savefig(out, dpi=dpi)
    return out


def draw_motion(relay_plan: Plan, velocity_limited_plan: Plan, out: str | os.PathLike[str],
                dpi: float = 120) -> str | os.PathLike[str]:
    """
    Draw one motion against time and save it to ``out`` (PNG).

    Three rows (torques, velocities with their limits, positions) for the
    paper's relay plan and the velocity-limited plan side by side.
    """
    return draw_plans([(relay_plan, 'relay (paper)'),
                       (velocity_limited_plan, 'velocity-limited')], out, dpi)


def draw_plans(plans: Sequence[tuple[Plan, str]], out: str | os.PathLike[str],
               dpi: float = 120) -> str | os.PathLike[str]:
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
