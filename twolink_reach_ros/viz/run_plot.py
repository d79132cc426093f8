"""
Plots of a recorded run: the planned motion against the measured one (no ROS).

:func:`plot_run` reads a run file with the one reader
(:func:`twolink_reach_ros.recording.run_file.read_run`) and draws one PNG: positions, velocities
with their limits and efforts with their limits against time, and beside
them the target on the map of R(M*) (drawn with pictures.boundary_pieces and
domain.boundary). It returns the data behind the picture (:class:`RunPlotData`).

- Time is the arm's clock (the joint states' stamps), in s from the start of
  the first trajectory; each trajectory starts where the reader says (its
  header stamp, else the "moving" status of its goal that follows it, else
  the run's window start, else its receipt in the arm's clock). The measured
  motion is the joint states of the run's window.
- Angles are the paper's: phi1 and the ABSOLUTE phi2 (the run's
  ``joint2_angle`` says how the messages measure joint 2; conventions.to_paper
  converts), because the velocity limits bound the absolute velocities.
- The planned motion comes from the trajectory points: between two points it
  is one quadratic p + v t + a t^2 / 2 (exact for our trajectories), sampled
  at the points and on a fine grid. Its effort is the points' effort when
  recorded, else the model's inverse dynamics of the accelerations,
  M2 = I2 phi2'', M1 = (I1 + m2 L^2) phi1'' + M2 (plant.nominal_inverse_dynamics),
  held over each segment as the trajectories define it.
- The measured motion is the joint states as recorded (velocities and
  efforts when present, NaN otherwise).
- A run with more than one trajectory (corrections) or a preempted one
  gets a vertical line at each trajectory's start and at the preemption; a
  trajectory is drawn up to the start of the next one or its preemption.
"""

from dataclasses import dataclass
import math
from pathlib import Path
from typing import Any, Iterable, Optional, Sequence, Union

from matplotlib.axes import Axes
from matplotlib.figure import Figure
import numpy as np
import numpy.typing as npt

from twolink_reach_ros.core.conventions import array_to_paper, CONVENTIONS, to_paper
from twolink_reach_ros.core.domain import boundary
from twolink_reach_ros.core.params import Arm, ParameterError, PARAMETERS
from twolink_reach_ros.core.plant import nominal_inverse_dynamics
from twolink_reach_ros.core.units import NS
from twolink_reach_ros.recording.mcap_io import McapFileError
from twolink_reach_ros.recording.run_file import read_run, TrajectoryMessage
from twolink_reach_ros.recording.run_summary import RunSummary
from twolink_reach_ros.viz.pictures import boundary_pieces, configuration_axes, fill_region

#: Samples of the fine grid over the planned motion (besides the points).
GRID = 1200
JOINT_COLOURS = ('#1f77b4', '#d62728')

Array = npt.NDArray[np.float64]


class RunPlotError(McapFileError):
    """A run file with nothing to plot (no joint states and no trajectory)."""


def _ordered(values: Iterable[float], order: Sequence[int] | None) -> list[float] | None:
    values = list(values)
    if order is None or len(values) < 2:
        return None
    try:
        return [float(values[i]) for i in order]
    except IndexError:
        return None


class _Trajectory:
    """One recorded trajectory, in the paper's angles, with its start in the arm's clock."""

    def __init__(self, message: TrajectoryMessage, names: Sequence[str], convention: str
                 ) -> None:
        self.goal_id = message.goal_id
        self.stamp_ns = message.stamp_ns
        assert isinstance(message.start_ns, int), 'run_data takes the trajectories that start'
        self.start_ns = message.start_ns
        joint_names = list(message.joint_names)
        order = [joint_names.index(n) for n in names] if all(
            n in joint_names for n in names) else [0, 1]
        self.time = np.array(message.time, dtype=float)
        fields: dict[str, Array | None] = {}
        for name in ('positions', 'velocities', 'accelerations', 'effort'):
            rows = [_ordered(row, order) for row in getattr(message, name)]
            fields[name] = np.array(rows, dtype=float) if rows and all(
                r is not None for r in rows) else None
        if fields['positions'] is None:
            raise RunPlotError('a trajectory of the run has points without positions of '
                               'both joints')
        self.positions = array_to_paper(fields['positions'], convention)
        self.velocities = (array_to_paper(fields['velocities'], convention)
                           if fields['velocities'] is not None else None)
        self.accelerations = (array_to_paper(fields['accelerations'], convention)
                              if fields['accelerations'] is not None else None)
        self.effort = fields['effort']

    def sample(self, t: Array
               ) -> tuple[Array, Array, Array, npt.NDArray[np.intp]]:
        """Positions, velocities, accelerations at ``t`` (s from this trajectory's start)."""
        tau = self.time
        index = np.clip(np.searchsorted(tau, t, side='right') - 1, 0, len(tau) - 1)
        dt = np.clip(t - tau[index], 0.0, None)[:, None]
        last = t >= tau[-1]
        dt[last] = 0.0
        p = self.positions[index]
        if self.velocities is None:
            # positions only: straight lines between the points
            nxt = np.minimum(index + 1, len(tau) - 1)
            span = np.where(nxt > index, tau[nxt] - tau[index], 1.0)[:, None]
            v = (self.positions[nxt] - p) / span
            v[last] = 0.0
            return p + v * dt, v, np.zeros_like(p), index
        v = self.velocities[index]
        a = (self.accelerations[index] if self.accelerations is not None
             else np.zeros_like(p))
        a = np.where(last[:, None], 0.0, a)
        return p + v * dt + 0.5 * a * dt * dt, v + a * dt, a, index


@dataclass(frozen=True)
class RunPlotData:
    """
    What :func:`plot_run` draws of a run file; times in s from ``t0_ns`` (the arm's clock).

    ``summary``: the file's :class:`RunSummary` (the goal, the verdict and
    its times, as ``replay --summary`` says them); ``measured_*``: the joint
    states of the window (NaN where a field is absent); ``planned_*``: the
    quadratic motion between the trajectory points, on a fine grid;
    ``point_*``: the points themselves; ``*_segment``: the index of the
    trajectory each belongs to; ``segment_lines``: the trajectory starts and
    preemptions drawn when there is more than one segment; ``start``,
    ``target`` and their ``displacement`` in the paper's angles.
    """

    summary: RunSummary
    convention: str
    joint_names: list[str]
    t0_ns: int
    measured_t: Array
    measured_position: Array
    measured_velocity: Array
    measured_effort: Array
    planned_t: Array
    planned_position: Array
    planned_velocity: Array
    planned_acceleration: Array
    planned_effort: Array
    planned_segment: npt.NDArray[np.int_]
    point_t: Array
    point_position: Array
    point_velocity: Array
    point_acceleration: Array
    point_effort: Array
    point_segment: npt.NDArray[np.int_]
    effort_source: Optional[str]
    trajectory_starts: Array
    preempted_at: Array
    segment_lines: Array
    velocity_limits: Optional[Array]
    torque_limits: Optional[Array]
    start: Optional[Array]
    target: Optional[Array]
    displacement: Optional[Array]
    parameters: Optional[Arm]


def run_data(path: Union[str, Path]) -> RunPlotData:
    """
    Return the data of a run file, as :func:`plot_run` draws it (see the module docstring).

    The file is read by the one reader, :func:`run_file.read_run` (routed as
    the recorder routed it: the joint states of the motion window, each
    trajectory with its start in the arm's clock). Raises McapFileError for
    an unreadable file and RunPlotError for one with nothing to plot.
    """
    run = read_run(path)
    summary = RunSummary.of(run, str(path))
    recorded = run.parameters
    parameters = None
    if all(name in recorded for name in PARAMETERS):
        try:
            parameters = Arm.from_mapping(recorded)
        except ParameterError:
            parameters = None
    verdict = summary.verdict.to_dict() if summary.verdict is not None else None
    convention = run.joint2_angle if run.joint2_angle in CONVENTIONS else 'absolute'
    names = list(recorded.get('joint_names') or (
        run.trajectories[0].joint_names if run.trajectories else ('joint1', 'joint2')))

    # -- the measured motion
    times, positions, velocities, efforts = [], [], [], []
    for state in run.joint_states:
        position = state.ordered('position', names)
        if position is None:
            continue
        times.append(state.stamp_ns)
        positions.append(to_paper(position, convention))
        velocity = state.ordered('velocity', names)
        velocities.append(to_paper(velocity, convention) if velocity else (math.nan,) * 2)
        measured = state.ordered('effort', names)
        efforts.append(measured if measured else (math.nan,) * 2)

    # -- the planned motion
    trajectories = [_Trajectory(m, names, convention) for m in run.trajectories
                    if len(m.time) and m.start_ns is not None]
    if not times and not trajectories:
        raise RunPlotError(f'{path}: no joint states and no trajectory to plot')
    trajectories.sort(key=lambda tr: tr.start_ns)
    preempted = {s.stamp_ns for s in run.statuses if s.state == 'preempted'
                 and isinstance(s.stamp_ns, int)}
    result = run.result
    if result is not None and result.outcome == 'preempted' and isinstance(
            result.end_stamp_ns, int):
        preempted.add(result.end_stamp_ns)
    cuts = sorted(preempted)
    t0 = trajectories[0].start_ns if trajectories else times[0]

    planned: dict[str, list[npt.NDArray[Any]]] = {
        k: [] for k in ('t', 'position', 'velocity', 'acceleration', 'effort', 'segment')}
    points: dict[str, list[npt.NDArray[Any]]] = {
        k: [] for k in ('t', 'position', 'velocity', 'acceleration', 'effort', 'segment')}
    effort_source = None
    span = max((tr.start_ns - t0) / NS + tr.time[-1] for tr in trajectories) \
        if trajectories else 0.0
    for k, trajectory in enumerate(trajectories):
        begin = (trajectory.start_ns - t0) / NS
        end = begin + trajectory.time[-1]
        later = [(tr.start_ns - t0) / NS for tr in trajectories[k + 1:]]
        later += [(c - t0) / NS for c in cuts if (c - t0) / NS > begin]
        if later:
            end = min(end, min(later))
        local_points = trajectory.time[trajectory.time <= end - begin + 1e-12]
        grid = np.linspace(0.0, end - begin, max(2, int(GRID * (end - begin) / span)
                                                 if span > 0 else 2))
        local = np.union1d(local_points, grid)
        p, v, a, index = trajectory.sample(local)
        if trajectory.effort is not None:
            effort = trajectory.effort[index]
            effort_source = effort_source or 'recorded'
        elif parameters is not None and trajectory.accelerations is not None:
            effort = np.asarray(nominal_inverse_dynamics(parameters, a), dtype=float)
            effort_source = effort_source or 'inverse_dynamics'
        else:
            effort = np.full_like(p, math.nan)
        planned['t'].append(begin + local)
        planned['position'].append(p)
        planned['velocity'].append(v)
        planned['acceleration'].append(a)
        planned['effort'].append(effort)
        planned['segment'].append(np.full(local.size, k))
        count = local_points.size
        points['t'].append(begin + local_points)
        points['position'].append(trajectory.positions[:count])
        points['velocity'].append(trajectory.velocities[:count]
                                  if trajectory.velocities is not None
                                  else np.full((count, 2), math.nan))
        points['acceleration'].append(trajectory.accelerations[:count]
                                      if trajectory.accelerations is not None
                                      else np.full((count, 2), math.nan))
        points['effort'].append(trajectory.effort[:count] if trajectory.effort is not None
                                else np.full((count, 2), math.nan))
        points['segment'].append(np.full(count, k))

    def joined(parts: Sequence[npt.NDArray[Any]], width: int = 2) -> npt.NDArray[Any]:
        if not parts:
            return np.zeros((0, width)) if width else np.zeros(0)
        return np.concatenate(parts)

    starts = np.array([(tr.start_ns - t0) / NS for tr in trajectories])
    cut_times = np.array([(c - t0) / NS for c in cuts])
    segmented = len(trajectories) > 1 or cut_times.size > 0
    start = target = None
    if verdict and isinstance(verdict.get('target'), list) and \
            isinstance(verdict.get('start'), list):
        try:
            start = np.array(to_paper(verdict['start'], convention))
            target = np.array(to_paper(verdict['target'], convention))
        except (TypeError, ValueError, IndexError):
            start = target = None
    if target is None and trajectories:
        start, target = trajectories[0].positions[0], trajectories[0].positions[-1]
    return RunPlotData(
        summary=summary,
        convention=convention,
        joint_names=names,
        t0_ns=t0,
        measured_t=(np.array(times, dtype=np.int64) - t0) / NS,
        measured_position=np.array(positions, dtype=float).reshape(-1, 2),
        measured_velocity=np.array(velocities, dtype=float).reshape(-1, 2),
        measured_effort=np.array(efforts, dtype=float).reshape(-1, 2),
        planned_t=joined(planned['t'], 0),
        planned_position=joined(planned['position']),
        planned_velocity=joined(planned['velocity']),
        planned_acceleration=joined(planned['acceleration']),
        planned_effort=joined(planned['effort']),
        planned_segment=joined(planned['segment'], 0).astype(int),
        point_t=joined(points['t'], 0),
        point_position=joined(points['position']),
        point_velocity=joined(points['velocity']),
        point_acceleration=joined(points['acceleration']),
        point_effort=joined(points['effort']),
        point_segment=joined(points['segment'], 0).astype(int),
        effort_source=effort_source,
        trajectory_starts=starts,
        preempted_at=cut_times,
        segment_lines=(np.union1d(starts, cut_times) if segmented else np.zeros(0)),
        velocity_limits=(np.array([parameters.max_velocity1, parameters.max_velocity2])
                         if parameters else None),
        torque_limits=(np.array([parameters.max_torque1, parameters.max_torque2])
                       if parameters else None),
        start=start,
        target=target,
        displacement=None if target is None else np.asarray(target) - np.asarray(start),
        parameters=parameters,
    )


def _draw(data: RunPlotData, out: Union[str, Path], dpi: float) -> None:
    fig = Figure(figsize=(13.0, 8.5))
    grid = fig.add_gridspec(3, 2, width_ratios=(3.0, 1.35), left=0.06, right=0.98,
                            bottom=0.07, top=0.95, wspace=0.18, hspace=0.28)
    position_ax = fig.add_subplot(grid[0, 0])
    velocity_ax = fig.add_subplot(grid[1, 0], sharex=position_ax)
    effort_ax = fig.add_subplot(grid[2, 0], sharex=position_ax)
    rows = ((position_ax, 'position', 'angle [rad]', None),
            (velocity_ax, 'velocity', 'velocity [rad/s]', data.velocity_limits),
            (effort_ax, 'effort', 'effort [N m]', data.torque_limits))
    symbols = {'position': '\\varphi', 'velocity': '\\dot\\varphi', 'effort': 'M'}
    for ax, name, label, limits in rows:
        for joint, colour in enumerate(JOINT_COLOURS):
            symbol = f'${symbols[name]}_{joint + 1}$'
            if data.planned_t.size:
                planned = getattr(data, f'planned_{name}')[:, joint]
                if name == 'effort':
                    ax.step(data.planned_t, planned, where='post', color=colour, ls='--',
                            lw=1.2, label=f'{symbol} planned')
                else:
                    ax.plot(data.planned_t, planned, color=colour, ls='--', lw=1.2,
                            label=f'{symbol} planned')
            measured = getattr(data, f'measured_{name}')[:, joint]
            if data.measured_t.size and np.isfinite(measured).any():
                ax.plot(data.measured_t, measured, color=colour, lw=3.0, alpha=0.3,
                        label=f'{symbol} measured', zorder=1)
            if limits is not None:
                for sign in (1.0, -1.0):
                    ax.axhline(sign * limits[joint], color=colour, ls=':', lw=1.0,
                               label=(f'limit of {symbol}' if sign > 0 else None))
        for x in data.segment_lines:
            ax.axvline(x, color='0.3', lw=0.9, ls='-.')
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        ax.legend(loc='best', fontsize=7, ncol=3)
    effort_ax.set_xlabel("time [s] (the arm's clock, from the first trajectory's start)")
    title = f'run of goal {data.summary.goal_id}'
    if data.effort_source == 'inverse_dynamics':
        effort_ax.set_title('planned efforts from the accelerations (inverse dynamics)',
                            fontsize=8)
    if data.segment_lines.size:
        title += ' (segments: trajectory starts and preemptions)'
    position_ax.set_title(title)
    map_ax = fig.add_subplot(grid[0:2, 1])
    _draw_map(map_ax, data)
    text_ax = fig.add_subplot(grid[2, 1])
    text_ax.axis('off')
    text_ax.text(0.0, 0.95, _summary(data), va='top', family='monospace', fontsize=8)
    fig.savefig(out, dpi=dpi)


def _draw_map(ax: Axes, data: RunPlotData) -> None:
    parameters = data.parameters
    displacement = data.displacement
    if parameters is None:
        ax.axis('off')
        ax.text(0.5, 0.5, 'no arm parameters recorded:\nno R(M*) map', ha='center')
        return
    _, outline, _, _ = boundary(parameters, 1024)
    fill_region(ax, outline, facecolor='#9ecae1', lw=0, label='$R(M^*)$')
    for piece in boundary_pieces(parameters):
        for sign in (1.0, -1.0):
            xy = sign * piece['points']
            ax.plot(xy[:, 0], xy[:, 1], color='#08519c', lw=1.0)
    extent = 1.2 * np.abs(outline).max(axis=0)
    if displacement is not None:
        extent = np.maximum(extent, 1.2 * np.abs(displacement))
        reachable = data.summary.reachable
        ax.plot(displacement[0], displacement[1], marker='*', ms=14, ls='none', mec='k',
                color={True: '#2ca02c', False: '#d62728', None: '#ff7f0e'}[reachable],
                label='target' + {True: ' (in R(M*))', False: ' (outside R(M*))',
                                  None: ' (from a moving start: R(M*) is for rest starts)'
                                  }[reachable])
    configuration_axes(ax, extent, 'the target on $R(M^*)$', fontsize=10)
    ax.legend(loc='upper left', fontsize=7)
    ax.grid(True, alpha=0.25)


def _summary(data: RunPlotData) -> str:
    """Return the text beside the map: the verdict's times by their names (docs/glossary.md)."""
    summary = data.summary

    def number(value: Optional[float], unit: str) -> str:
        return f'{value:.4g} {unit}' if isinstance(value, (int, float)) else 'n/a'
    rest = summary.reachable is not None
    lines: list[tuple[str, object]] = [
        ('goal', summary.goal_id),
        ('plan', summary.verdict.plan if summary.verdict is not None else None),
        ('in R(M*)', summary.reachable if rest else 'n/a (moving start)'),
        # T is the paper's T* from rest; from a moving start it is T_unconstrained
        ('T = T*' if rest else 'T_unconstrained', number(summary.T, 's')),
        ('T_v', number(summary.T_v, 's')),
        ('planned_T', number(summary.planned_T, 's')),
        ('joint 2', f'{data.convention} in the messages,'),
        ('', 'absolute phi2 here'),
        ('trajectories', data.trajectory_starts.size)]
    if data.preempted_at.size:
        lines.append(('preempted at',
                      ', '.join(f'{t:.3f}' for t in data.preempted_at) + ' s'))
    return '\n'.join(f'{name:<17}{value}' for name, value in lines)


def plot_run(path: Union[str, Path], out: Union[str, Path], dpi: float = 110) -> RunPlotData:
    """
    Draw the run file ``path`` into the PNG ``out``; return the data behind it.

    The data is :func:`run_data`'s :class:`RunPlotData`: ``measured_*`` (the
    joint states), ``planned_*`` (the quadratic motion between the trajectory
    points), ``point_*`` (the points themselves), ``segment_lines``, the
    limits, the target's displacement, the file's summary and more. Raises
    McapFileError (RunPlotError, a subclass, for a file with nothing to plot).
    """
    data = run_data(path)
    _draw(data, out, dpi)
    return data
