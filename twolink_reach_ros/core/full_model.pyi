# Types of full_model.py for mypy (the module is a kernel, compiled by Cython from its own
# source with the C types of full_model.pxd; its source carries no annotations, which Cython
# would read as C types too).

from typing import Any, List, Optional, Sequence, Tuple

BANG_POSITIVE: int
BANG_NEGATIVE: int
FREE: int
HOLD_POSITIVE: int
HOLD_NEGATIVE: int
PEAK_MARGIN: float
MAX_ARCS: int
MAX_THETA: int
MAX_STEPS: int
KERNEL: Any


def accelerations(inertia_psi: float, inertia2: float, k: float, phi1: float, phi2: float,
                  w1: float, w2: float, q1: float, q2: float) -> Tuple[float, float]: ...


def relay_newton(flow: 'Flow', signs1: List[int], signs2: List[int], z: Sequence[float],
                 x0: Sequence[float], target: Sequence[float], iterations: int,
                 tol_end: float, tol_accept: float) -> Tuple[bool, List[float], float]: ...


class Flow:
    J: float
    I2: float
    M: float
    a1: float
    a2: float
    k: float
    tol: float
    n: int
    ntheta: int
    nsteps: int
    failed: int
    frozen: bool
    xs: List[float]
    jac: List[float]
    peak: List[float]
    law: List[float]
    grad: List[float]
    point: List[float]
    first_step: List[int]
    step_t: List[float]
    step_h: List[float]

    def __init__(self, J: float, I2: float, M: float, a1: float, a2: float,
                 k: float) -> None: ...
    def set_arcs(self, n: int, codes1: Sequence[int], codes2: Sequence[int],
                 free1: Sequence[int], free2: Sequence[int], ntheta: int) -> None: ...
    def evaluate(self, i: int, p1: float, p2: float, w1: float, w2: float,
                 jac: bool) -> None: ...
    def hold_gradient(self, i: int, p1: float, p2: float, w1: float, w2: float,
                      joint: int) -> None: ...
    def run(self, x0: Sequence[float], theta: Sequence[float], tol: float, with_jac: bool,
            record: bool) -> bool: ...
    def integrate(self, tol: float, with_jac: bool, record: bool) -> bool: ...
    def freeze(self) -> None: ...
    def dense_step(self, idx: int, ny: int) -> None: ...
    def dense_at(self, idx: int, t: float, ny: int) -> None: ...


class Trajectory:
    J: float
    I2: float
    M: float
    k: float
    T: float
    n: int
    count: int
    codes1: List[int]
    codes2: List[int]
    starts: List[float]
    m1: List[float]
    m2: List[float]
    step_arc: List[int]
    step_t: List[float]
    step_h: List[float]
    coefficients: List[float]

    def __init__(self, J: float, I2: float, M: float, k: float, arcs: Sequence[Any],
                 T: float, steps: Sequence[Any]) -> None: ...
    def locate(self, t: float) -> int: ...
    def evaluate(self, t: float, k: int) -> None: ...
    def at(self, t: float) -> Tuple[float, ...]: ...
    def sample(self, times: Sequence[float]) -> List[float]: ...
    def peaks(self) -> Tuple[float, float]: ...


class QP:
    n: int
    m: int
    meq: int
    nact: int

    def __init__(self) -> None: ...
    def solve(self) -> int: ...


class Planner:
    flow: Flow
    qp: QP
    J: float
    I2: float
    M: float
    a1: float
    a2: float
    k: float
    n: int
    nt: int
    neq: int
    npc: int
    iterations: int
    passes: int
    status: int
    stop: bool
    objective: bool
    trace: bool
    elastic: bool
    rho_e: float
    tol: float
    end_error: float
    violation: float
    T: float
    worst: float
    worst_s: float
    worst_arc: int
    worst_c1: int
    worst_c2: int
    theta: List[float]
    pc_arc: List[int]
    pc_slot: List[int]
    pc_value: List[float]

    def __init__(self, J: float, I2: float, M: float, a1: float, a2: float,
                 k: float) -> None: ...
    def set_coupling(self, k: float) -> None: ...
    def set_problem(self, x0: Sequence[float], target: Sequence[float], stop: bool) -> None: ...
    def set_arcs(self, codes1: Sequence[int], codes2: Sequence[int], taus: Sequence[float],
                 values1: Sequence[float], values2: Sequence[float]) -> None: ...
    def arcs(self) -> List[Tuple[int, int, float, float, float]]: ...
    def sqp(self, max_iter: int, tol_end: float) -> int: ...
    def certify(self) -> float: ...
    def solve(self, rounds: int, tol_end: float, needle: float) -> int: ...
    def trajectory(self, tol: float) -> Optional[Trajectory]: ...
    def pick(self, banned: List[Any]) -> bool: ...
    def insert(self, i: int, s: float, c1: int, c2: int) -> None: ...
    def violated(self) -> bool: ...
    def touch_at(self, c: int) -> None: ...
    def signature(self) -> Tuple[int, ...]: ...
    def cleanup_public(self) -> bool: ...
    def touch_public(self) -> bool: ...
