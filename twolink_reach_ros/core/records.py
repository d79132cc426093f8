"""
One typed, frozen record per message schema of the system (pure: no ROS).

The verdict (server), the status (simulator), the result (server) and the
recorder's announcement of a closed file are JSON objects in std_msgs/String
messages. Each has exactly one home here:
a frozen dataclass listing every field with its default, written with
:func:`dataclasses.asdict`, so every message carries every field (null
where it does not apply) and no code merges dicts by hand. Reading is
tolerant (:meth:`Record.from_json`): unknown keys are ignored and missing
ones take their defaults, so a reader never breaks on an older or newer
writer. The schema tables of docs/nodes-and-messages.md are generated from the field metadata
(:func:`schema_markdown`) and a test keeps them equal.

Units are SI at this boundary: rad, rad/s, s, N m; stamps are integer
nanoseconds of the arm's clock (builtin_interfaces/Time as one integer).
"""

from dataclasses import asdict, dataclass, Field, field, fields
import json
import math
from typing import Any, ClassVar, Mapping, overload, Self, TYPE_CHECKING, TypeVar

_T = TypeVar('_T')


@overload
def _doc(text: str) -> None: ...


@overload
def _doc(text: str, default: _T) -> _T: ...


def _doc(text: str, default: object = None) -> Any:
    """
    Return a record's field: its default (None unless given) and its meaning (``doc``).

    To the type checker the default itself (what the field's annotation
    must accept), to the dataclass the Field that carries both: hence Any.
    """
    return field(default=default, metadata={'doc': text})


def _finite_or_none(value: object) -> object:
    """JSON has no NaN or infinity: such numbers become null."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, (list, tuple)):
        return [_finite_or_none(v) for v in value]
    if isinstance(value, dict):
        return {k: _finite_or_none(v) for k, v in value.items()}
    return value


class Record:
    """What the records share: JSON out, tolerant JSON in."""

    if TYPE_CHECKING:           # every record is a dataclass, with the dataclass's __init__
        __dataclass_fields__: ClassVar[dict[str, Field[Any]]]

        def __init__(self, **values: Any) -> None: ...

    def to_dict(self) -> dict[str, Any]:
        """Return every field by name (lists and dicts as JSON wants them)."""
        # (Any: the values are of every JSON type)
        return {key: _finite_or_none(value) for key, value in asdict(self).items()}

    def to_json(self) -> str:
        """Return the record as one JSON object (every field, null where unset)."""
        return json.dumps(self.to_dict())

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> Self:
        """Build from a mapping: unknown keys are ignored, missing ones default."""
        names = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in values.items() if k in names})

    @classmethod
    def from_json(cls, text: str | bytes | bytearray) -> Self | None:
        """Parse a JSON object; None when the text is not one."""
        try:
            values = json.loads(text)
        except (TypeError, ValueError):
            return None
        return cls.from_dict(values) if isinstance(values, dict) else None

    def replace(self, **changes: Any) -> Self:
        """Return a copy with some fields changed."""
        values = asdict(self)
        values.update(changes)
        return type(self)(**values)


@dataclass(frozen=True)
class VerdictRecord(Record):
    """The answer to one goal (``twolink/verdict``) or one CLI target."""

    goal_id: str | None = _doc("the goal id: the goal's header.frame_id, or goal-N made by the "
                               'server; null on the command line')
    accepted: bool = _doc('false when the goal could not be planned or executed (see error)',
                          False)
    error: str | None = _doc('why not, one line; null when accepted')
    joint2_angle: str = _doc('the convention of start, target, their velocities and the '
                             'trajectory: "relative" (q2 = phi2 - phi1, as URDF joints) or '
                             '"absolute" (phi2 of the paper)', 'absolute')
    start: list[float] | None = _doc('start configuration [rad]')
    start_velocity: list[float] | None = _doc('start joint velocities [rad/s]')
    target: list[float] | None = _doc('target configuration [rad]')
    reachable: bool | None = _doc("in R(M*): the paper's relay keeps both velocity limits "
                                  '(rest starts only); with a com_offset, in R_d(M*): the '
                                  "full model's minimum-switching relay keeps them (null when "
                                  'that relay is not found)')
    region: str | None = _doc('Phi0, Phi1 or Phi2 of (3.2), (3.5), (3.8) (rest starts only)')
    alpha: int | None = _doc('alpha of (3.2), (3.5), (3.8) (rest starts only)')
    k: int | None = _doc('k of (3.8), on Phi0 only')
    T: float | None = _doc("the minimum time under the torque limits alone [s]: the paper's T* "
                           '(3.3)/(3.6) for a rest start')
    switching_times: dict[str, list[float]] | None = _doc(
        '{"M1": [...], "M2": [...]}: switching instants of the '
        "paper's relay [s from the start] (rest starts only); of plan full_model or "
        "full_stop, that plan's")
    torques: dict[str, list[float | None]] | None = _doc(
        '{"M1": [...], "M2": [...]}: the torques of the relay between its switchings [N m] '
        "(rest starts only); of plan full_model or full_stop, that plan's, null where a "
        'torque holds a velocity at its limit')
    peak_velocity: list[float] | None = _doc("[w1, w2]: peak |link velocity| of the paper's relay "
                                             '[rad/s] (rest starts only; with a com_offset, of '
                                             "the full model's minimum-switching relay)")
    violated: list[str] | None = _doc('names of the velocity limits the relay breaks (rest '
                                      'starts only; with a com_offset, that of reachable)')
    T_unconstrained: float | None = _doc('the minimum time under the torque limits alone [s] '
                                         '(equals T)')
    time_optimal_T: float | None = _doc('T_v: the minimum time under the torque and velocity '
                                        'limits [s]')
    min_time_attainable: bool | None = _doc('true when T_v = T_unconstrained')
    plan: str | None = _doc('the plan of `segments`: "relay" (in R(M*)), "velocity_limited" '
                            '(from rest, outside R(M*)), "moving_start" or "stop"; with a '
                            "com_offset (link 2 not balanced) the full model's, "
                            '"full_model" '
                            '(region, alpha, k, T, T_unconstrained and min_time_attainable '
                            'null) or "full_stop"')
    planned_T: float | None = _doc('duration of that plan [s] (T_v, or more with a torque margin)')
    switching_count: int | None = _doc('torque changes of that plan, both drives counted')
    segments: list[list[float | None]] | None = _doc(
        "[[t_start, M1, M2], ...]: the plan's piecewise-constant torques [s from the start of "
        'the motion, N m]; of the full model its arcs, a torque that holds a velocity at its '
        'limit null')
    trajectory: bool = _doc('true when a trajectory is published for this goal', False)
    preempts: str | None = _doc('the goal id whose motion this goal preempts, or null')
    start_stamp_ns: int | None = _doc("when the motion starts, in the arm's clock [ns]; null "
                                      'when it starts on receipt')
    stream: bool = _doc('true for a streamed target (twolink/target; goal_id names the '
                        'stream): when the stream starts (or its first target is refused), '
                        'when a target is refused (the stream goes on), when one is accepted '
                        'again after refusals', False)


@dataclass(frozen=True)
class StatusRecord(Record):
    """What the simulator says of a motion (``twolink/status``): an optional hint."""

    goal_id: str | None = _doc('the goal id of the trajectory (its header.frame_id)')
    state: str = _doc('"moving", "done", "preempted" or "aborted"', 'moving')
    stamp_ns: int | None = _doc('simulated time of the event [ns]')
    reason: str | None = _doc('why a trajectory was aborted or refused, one line')
    joint2_angle: str = _doc('convention of position and velocity', 'absolute')
    position: list[float] | None = _doc('the state at the event [rad]')
    velocity: list[float] | None = _doc('the state at the event [rad/s]')
    final_position_error: list[float] | None = _doc('done: |position - last point| per joint '
                                                    '[rad]')
    final_velocity_error: list[float] | None = _doc('done: |velocity| per joint [rad/s]')
    joint_states_published: int | None = _doc(
        'joint states published during the motion (not the one at its start when that one '
        'ended the motion before: it belongs to that one)')
    wall_duration: float | None = _doc('wall time the motion took [s]')
    lateness: float | None = _doc('moving (and aborted): how long after its non-zero '
                                  'header.stamp the trajectory arrived [s], negative when '
                                  'before it; null for a stamp of zero')
    late_trajectories: int | None = _doc('stamped trajectories that arrived after their stamp, '
                                         'since the simulator started')


@dataclass(frozen=True)
class ResultRecord(Record):
    """The server's own result of one accepted goal (``twolink/result``)."""

    goal_id: str | None = _doc('the goal id')
    outcome: str = _doc('"succeeded", "aborted", "preempted" or "rejected"', 'aborted')
    reason: str | None = _doc('why, when not succeeded')
    joint2_angle: str = _doc('convention of position and velocity', 'absolute')
    final_position_error: list[float] | None = _doc('|position - target| per joint at the end '
                                                    '[rad]')
    final_velocity_error: list[float] | None = _doc('|velocity| per joint at the end [rad/s]')
    duration: float | None = _doc('measured: from the start of the motion to its end [s]')
    planned_T: float | None = _doc('the duration of the plan [s]')
    corrections: int = _doc('correction trajectories sent after the first', 0)
    start_stamp_ns: int | None = _doc("start of the motion in the arm's clock [ns]")
    end_stamp_ns: int | None = _doc("end of the motion in the arm's clock [ns]")
    position: list[float] | None = _doc('the measured state at the end [rad]')
    velocity: list[float] | None = _doc('the measured state at the end [rad/s]')


#: What a RecordedRecord's ``kind`` says: a goal's run, a stop's, a stream's, the outside file.
RECORDED_KINDS = ('goal', 'stop', 'stream', 'outside')


@dataclass(frozen=True)
class RecordedRecord(Record):
    """The recorder's word that a file is closed (``twolink/recorded``): one per file."""

    kind: str = _doc('"goal", "stop" (a stop of the stop service), "stream" (a streamed '
                     "target's run) or \"outside\" (the outside file: what belonged to no run)",
                     'goal')
    goal_id: str | None = _doc("the run's goal id (a stop's stop-N, a stream's id; the goal's "
                               'header.frame_id, or the id the server gave it); null for the '
                               'outside file')
    path: str | None = _doc('the absolute path of the closed file: complete, with its summary and '
                            'footer, unless error says why not; null when nothing was written')
    messages: int = _doc('messages written to the file', 0)
    messages_lost: int = _doc("messages that DDS reported lost (their publisher's history "
                              'overflowed before the recorder took them) that may be the '
                              "file's: joint states, clock and markers stamped in the gap "
                              "that meets the run's motion, other topics' while the file was "
                              'open (the outside file: every loss while it was open); the '
                              "file's `messages_lost` metadata has them by topic", 0)
    end: str | None = _doc('what ended the run: its end status ("done", "preempted", "aborted") '
                           "or its result's outcome, whichever came first, \"verdict\" (no "
                           'trajectory followed), "superseded", "no-verdict", "max-duration" or '
                           '"shutdown" (the recorder stopped); for the outside file "shutdown", '
                           '"rolled over: ..." or "given up" (a disk error)')
    outcome: str | None = _doc("the run's outcome (the result's, else the end status's), or null")
    goal_received: bool | None = _doc('false when the goal message never reached the recorder (a '
                                      'stop has none); null for the outside file')
    recorder: str | None = _doc("the recorder node's fully qualified name: one record per "
                                'recorder that recorded the run')
    error: str | None = _doc('why the file is not complete (an unusable output_dir, a full disk), '
                             'one line; null when it is')


def schema_markdown(record_class: type[Record]) -> str:
    """Return the Markdown table (field | default | meaning) of a record class."""
    lines = ['| field | default | meaning |', '| --- | --- | --- |']
    for item in fields(record_class):
        default = json.dumps(item.default)
        lines.append(f'| `{item.name}` | `{default}` | {item.metadata["doc"]} |')
    return '\n'.join(lines)
