"""
Plots of recorded runs, from synthetic recordings: the data behind the picture (no ROS).

The run files are written with mcap_io.BagWriter from messages serialised
by the independent rosbags; their motions come from the planner (the
input). The checks compare the plot's curves with the values written into
the file, converted to the paper's angles here, and with the exact motion;
never pixels.
"""

import json
from pathlib import Path

import numpy as np
import pytest
from test_mcap_io import cdr, header, PARAMETERS, STORE

from twolink_reach_ros.core.planner import plan_goal
from twolink_reach_ros.core.sampling import trajectory_points
from twolink_reach_ros.core.units import NS
from twolink_reach_ros.recording import mcap_io, rosbag2_format
from twolink_reach_ros.viz.run_plot import plot_run, run_data, RunPlotError

WALL = 1_700_000_000 * NS
QOS = [rosbag2_format.qos_profile(depth=1000)]
TYPES = {'js': 'sensor_msgs/msg/JointState', 'str': 'std_msgs/msg/String',
         'traj': 'trajectory_msgs/msg/JointTrajectory'}


def to_joint(phi, convention):
    """Return joint values of the paper's (n x 2) phi (the test's own conversion)."""
    q = np.array(phi, dtype=float)
    if convention == 'relative':
        q[..., 1] -= q[..., 0]
    return q


def to_phi(q, convention):
    phi = np.array(q, dtype=float)
    if convention == 'relative':
        phi[..., 1] += phi[..., 0]
    return phi


def duration(ns):
    return STORE.types['builtin_interfaces/msg/Duration'](
        sec=int(ns // NS), nanosec=int(ns % NS))


def trajectory_cdr(motion, convention, goal_id, effort=False, stamp_ns=0,
                   sample_period=0.05, names=('joint1', 'joint2')):
    points = trajectory_points(motion, sample_period, convention)
    order = [0, 1] if names == ('joint1', 'joint2') else [1, 0]
    messages = []
    for i, ns in enumerate(points.time_ns.tolist()):
        messages.append(STORE.types['trajectory_msgs/msg/JointTrajectoryPoint'](
            positions=points.positions[i][order], velocities=points.velocities[i][order],
            accelerations=points.accelerations[i][order],
            effort=points.efforts[i][order] if effort else np.array([], dtype=float),
            time_from_start=duration(ns)))
    data = cdr(TYPES['traj'], header=header(stamp_ns // NS, stamp_ns % NS, goal_id),
               joint_names=list(names), points=messages)
    return data, points


def state_cdr(q, v, effort, stamp_ns, names=('joint1', 'joint2')):
    order = [0, 1] if names == ('joint1', 'joint2') else [1, 0]
    return cdr(TYPES['js'], header=header(stamp_ns // NS, stamp_ns % NS),
               name=list(names), position=np.asarray(q)[order],
               velocity=np.asarray(v)[order], effort=np.asarray(effort)[order])


def string(payload):
    return cdr(TYPES['str'], data=json.dumps(payload))


class Run:
    """A synthetic run file of one goal, written in arrival order."""

    def __init__(self, path, goal_id='g1', convention='absolute', parameters=True):
        self.writer = mcap_io.BagWriter(path)
        self.path = path
        self.goal_id = goal_id
        self.convention = convention
        self.log = WALL
        if parameters:
            self.writer.add_metadata(mcap_io.PARAMETERS_RECORD, mcap_io.parameters_record(
                PARAMETERS, ['joint1', 'joint2']))
        self.writer.add_metadata(mcap_io.RUN_RECORD, {'goal_id': goal_id, 'end': 'done'})
        self.states = []

    def write(self, topic, kind, data):
        self.log += 1_000_000
        self.writer.write(topic, TYPES[kind], self.log, data, QOS)

    def verdict(self, plan):
        record = plan.record(self.convention, goal_id=self.goal_id, trajectory=True)
        self.write('/twolink/verdict', 'str', string(record.to_dict()))

    def status(self, state, stamp_ns, **fields):
        self.write('/twolink/status', 'str', string(dict(
            goal_id=self.goal_id, state=state, stamp_ns=stamp_ns,
            joint2_angle=self.convention, **fields)))

    def trajectory(self, motion, **options):
        data, points = trajectory_cdr(motion, self.convention, self.goal_id, **options)
        self.write('/twolink/trajectory', 'traj', data)
        return points

    def motion(self, motion, start_ns, until=None, names=('joint1', 'joint2')):
        """Joint states at 100 Hz of the exact motion from ``start_ns``."""
        end = motion.T if until is None else until
        times = np.arange(0.0, end + 0.25, 0.01)
        positions, velocities, _ = motion.sample(times)
        efforts = motion.efforts(times)
        for t, p, v, e in zip(times, positions, velocities, efforts):
            stamp = start_ns + int(round(t * 1e9))
            q, w = to_joint(p, self.convention), to_joint(v, self.convention)
            self.write('/joint_states', 'js', state_cdr(q, w, e, stamp, names))
            self.states.append((stamp, p, v, e))

    def close(self):
        self.writer.close()
        return self.path


def plan_from(start, displacement):
    """Plan in the paper's phi (params.yaml's arm, whose own convention is relative)."""
    return plan_goal(PARAMETERS.replace(joint2_angle='absolute'), start,
                     (start[0] + displacement[0], start[1] + displacement[1]))


def quadratic(data, t):
    """Return the motion at ``t`` from the recorded point before it: p + v dt + a dt^2 / 2."""
    i = np.searchsorted(data.point_t, t, side='right') - 1
    i = np.clip(i, 0, data.point_t.size - 1)
    dt = (t - data.point_t[i])[:, None]
    return (data.point_position[i] + data.point_velocity[i] * dt
            + 0.5 * data.point_acceleration[i] * dt ** 2)


@pytest.mark.parametrize('convention', ['absolute', 'relative'])
def test_the_curves_are_the_recorded_states_and_points(tmp_path, convention):
    plan = plan_from((0.2, -0.4), (1.3, 0.4))              # outside R(M*): velocity-limited
    motion = plan.motion
    run = Run(tmp_path / 'run.mcap', convention=convention)
    run.verdict(plan)
    points = run.trajectory(motion)
    start = 40 * NS + 123
    run.status('moving', start)
    run.motion(motion, start, names=('joint2', 'joint1'))   # names in the other order
    run.status('done', start + int(motion.T * 1e9))
    if convention == 'absolute':          # one picture is enough: drawing takes a second
        data = plot_run(run.close(), tmp_path / 'run.png')
        assert (tmp_path / 'run.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    else:
        data = run_data(run.close())
    assert data.convention == convention and data.summary.goal_id == 'g1'
    # measured: the joint states written in the motion window (the router's, from "moving"
    # to "done"), in the paper's angles, by name
    end = start + int(motion.T * 1e9)
    window = [s for s in run.states if start <= s[0] <= end]
    assert 0 < len(window) < len(run.states)
    stamps = np.array([s[0] for s in window])
    assert np.allclose(data.measured_t, (stamps - start) / 1e9, rtol=0, atol=1e-12)
    for k, name in ((1, 'position'), (2, 'velocity'), (3, 'effort')):
        written = np.array([s[k] for s in window])
        if name != 'effort':      # written in the convention, read back converted
            written = to_phi(to_joint(written, convention), convention)
        assert np.allclose(getattr(data, f'measured_{name}'), written, rtol=0, atol=1e-15)
    # points: the trajectory as written, converted to the paper's angles here
    assert np.allclose(data.point_t, points.time_ns / 1e9, rtol=0, atol=1e-15)
    for name, values in (('position', points.positions), ('velocity', points.velocities),
                         ('acceleration', points.accelerations)):
        assert np.allclose(getattr(data, f'point_{name}'), to_phi(values, convention), rtol=0,
                           atol=1e-15)
    # planned: at the points the points, between them the quadratic of the point before
    at_points = np.isin(data.planned_t, data.point_t)
    assert at_points.sum() == data.point_t.size
    assert np.allclose(data.planned_position[at_points], data.point_position,
                       rtol=0, atol=1e-15)
    assert np.allclose(data.planned_position, quadratic(data, data.planned_t),
                       rtol=0, atol=1e-12)
    assert data.planned_t.size > 1000
    # and that is the planner's exact motion (the points are exact)
    exact, rate, _ = motion.sample(data.planned_t)
    assert np.max(np.abs(data.planned_position - exact)) < 1e-9
    assert np.max(np.abs(data.planned_velocity - rate)) < 1e-8
    # no efforts in the points: inverse dynamics of the accelerations = the plan's torques
    assert data.effort_source == 'inverse_dynamics'
    segments = np.asarray(plan.record().segments)
    index = np.searchsorted(segments[:, 0], data.planned_t, side='right') - 1
    near = np.min(np.abs(data.planned_t[:, None] - segments[None, :, 0]), axis=1) < 1e-6
    inside = (data.planned_t < motion.T - 1e-6) & ~near
    assert np.allclose(data.planned_effort[inside], segments[index[inside], 1:],
                       rtol=0, atol=1e-12)
    # limits, target, map
    assert data.velocity_limits.tolist() == [PARAMETERS.max_velocity1,
                                             PARAMETERS.max_velocity2]
    assert data.torque_limits.tolist() == [PARAMETERS.max_torque1, PARAMETERS.max_torque2]
    assert np.allclose(data.displacement, (1.3, 0.4), atol=1e-12)
    assert data.summary.reachable is False and data.segment_lines.size == 0


def test_recorded_efforts_are_drawn_as_recorded(tmp_path):
    plan = plan_from((0.0, 0.0), (0.3, 0.2))
    run = Run(tmp_path / 'run.mcap')
    run.verdict(plan)
    points = run.trajectory(plan.motion, effort=True, sample_period=0.0)
    run.status('moving', 0)
    run.motion(plan.motion, 0)
    data = run_data(run.close())
    assert data.effort_source == 'recorded' and data.summary.reachable is True
    assert np.array_equal(data.point_effort, points.efforts)
    # only the switching instants: the fine grid carries the quadratics between them
    assert data.point_t.size == len(points) < 10 and data.planned_t.size > 500
    assert np.allclose(data.planned_position, quadratic(data, data.planned_t),
                       rtol=0, atol=1e-12)


def test_a_corrected_run_is_marked_at_each_trajectory_start(tmp_path):
    first = plan_from((0.0, 0.0), (0.4, 0.3))
    correction = plan_from(first.motion.end, (0.002, -0.001))
    run = Run(tmp_path / 'run.mcap')
    run.verdict(first)
    run.trajectory(first.motion)
    run.status('moving', 10 * NS)
    run.motion(first.motion, 10 * NS)
    second_start = 10 * NS + int(first.motion.T * 1e9) + 300_000_000
    run.trajectory(correction.motion)                       # stamp 0: starts on receipt
    run.status('moving', second_start)
    run.motion(correction.motion, second_start)
    data = run_data(run.close())
    expected = [0.0, (second_start - 10 * NS) / 1e9]
    assert np.allclose(data.trajectory_starts, expected, rtol=0, atol=1e-12)
    assert np.allclose(data.segment_lines, expected, rtol=0, atol=1e-12)
    assert sorted(set(data.planned_segment.tolist())) == [0, 1]
    second = data.planned_segment == 1
    assert data.planned_t[second].min() == pytest.approx(expected[1], abs=1e-12)


def test_a_preempted_run_is_cut_where_it_was_preempted(tmp_path):
    plan = plan_from((0.0, 0.0), (0.5, 0.5))
    cut = 5 * NS + int(0.5 * plan.motion.T * 1e9)
    run = Run(tmp_path / 'run.mcap')
    run.verdict(plan)
    run.trajectory(plan.motion, stamp_ns=5 * NS)            # a preempting trajectory: stamped
    run.motion(plan.motion, 5 * NS, until=0.5 * plan.motion.T)
    run.status('preempted', cut)
    data = run_data(run.close())
    assert data.trajectory_starts.tolist() == [0.0]      # its header stamp, no status
    assert np.allclose(data.segment_lines, [0.0, (cut - 5 * NS) / 1e9], atol=1e-12)
    assert data.planned_t.max() <= (cut - 5 * NS) / 1e9 + 1e-12
    assert data.preempted_at.tolist() == [(cut - 5 * NS) / 1e9]


def test_without_parameters_there_are_no_limits_and_no_map(tmp_path):
    plan = plan_from((0.0, 0.0), (0.3, 0.2))
    run = Run(tmp_path / 'run.mcap', parameters=False)
    run.trajectory(plan.motion)
    run.motion(plan.motion, 0)
    data = plot_run(run.close(), tmp_path / 'run.png')
    assert data.velocity_limits is None and data.parameters is None
    assert np.isnan(data.planned_effort).all()
    # no status and no stamp: the trajectory starts at the arm's clock when it arrived
    # (received 1 ms of log time before the first joint state, stamped 0)
    assert data.t0_ns == run.states[0][0] - 1_000_000
    assert (tmp_path / 'run.png').stat().st_size > 10_000


@pytest.mark.parametrize('content', [None, b'', b'not an mcap file at all', 'truncated'])
def test_bad_files_are_one_line_errors(tmp_path, content):
    path = tmp_path / 'bad.mcap'
    if content == 'truncated':
        good = Run(tmp_path / 'good.mcap')
        good.motion(plan_from((0, 0), (0.1, 0.1)).motion, 0)
        content = Path(good.close()).read_bytes()[:-100]
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(mcap_io.McapFileError) as error:
        plot_run(path, tmp_path / 'out.png')
    assert '\n' not in str(error.value) and str(path) in str(error.value)
    assert not (tmp_path / 'out.png').exists()


def test_a_run_with_nothing_to_plot_is_a_run_plot_error(tmp_path):
    run = Run(tmp_path / 'empty.mcap')
    run.status('moving', 0)
    with pytest.raises(RunPlotError, match='no joint states and no trajectory'):
        plot_run(run.close(), tmp_path / 'out.png')
    assert issubclass(RunPlotError, mcap_io.McapFileError)


@pytest.mark.parametrize('velocity, names', [((0.0, 0.0), ('T = T*', 'T_v', 'planned_T')),
                                             ((0.1, -0.2), ('T_unconstrained', 'T_v',
                                                            'planned_T'))])
def test_the_summary_names_the_times_in_full_inside_the_picture(tmp_path, monkeypatch,
                                                                velocity, names):
    # a moving start's summary said "T_unconstr 5.714 s", cut off by the picture's edge
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    figures = []
    save = Figure.savefig
    monkeypatch.setattr(Figure, 'savefig',
                        lambda figure, *a, **k: figures.append(figure) or save(figure, *a, **k))
    arm = PARAMETERS.replace(joint2_angle='absolute')
    plan = plan_goal(arm, (0.0, 0.0), (0.5, 0.3), start_velocity=velocity)
    run = Run(tmp_path / 'run.mcap')
    run.verdict(plan)
    run.trajectory(plan.motion)
    run.status('moving', 0)
    run.motion(plan.motion, 0)
    plot_run(run.close(), tmp_path / 'run.png')
    figure = figures[0]
    FigureCanvasAgg(figure)
    renderer = figure.canvas.get_renderer()
    summary = next(text for ax in figure.axes for text in ax.texts
                   if text.get_text().startswith('goal'))
    lines = dict(line.split(None, 1) if ' ' in line.strip() else (line, '')
                 for line in summary.get_text().replace('T = T*', 'T=T*').splitlines())
    record = plan.record()
    for name, field in zip(names, ('T', 'time_optimal_T', 'planned_T')):
        assert lines[name.replace(' = ', '=')] == f'{getattr(record, field):.4g} s'
    box = summary.get_window_extent(renderer)
    assert box.x1 <= figure.bbox.x1 and box.y0 >= figure.bbox.y0
