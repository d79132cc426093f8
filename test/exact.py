"""
Independent exact integration of (2.1) for the tests.

Knows nothing of the planner's segments: it takes only the control, as
switching times and torque values per drive, and integrates the physical
equations (I1 + m2 L^2) phi1'' = M1 - M2, I2 phi2'' = M2 exactly over each
interval where both torques are constant.
"""


def torque_at(switching_times, values, t):
    """Return the relay value on the interval that holds ``t``."""
    index = 0
    for s in switching_times:
        if t >= s:
            index += 1
    return values[index]


def integrate(parameters, start, switching_times, torque_values, T, record=False):
    """
    Integrate from rest at ``start`` to time T; return (position, velocity[, log]).

    ``log`` lists (t, position, velocity) at every instant where a torque
    switches, for peak checks.
    """
    p = parameters
    inertia1 = p.inertia1 + p.link2_mass * p.link_length ** 2
    instants = sorted({0.0, T, *switching_times['M1'], *switching_times['M2']})
    instants = [t for t in instants if 0.0 <= t <= T]
    x = [float(start[0]), float(start[1])]
    v = [0.0, 0.0]
    log = [(0.0, tuple(x), tuple(v))]
    for a, b in zip(instants, instants[1:]):
        mid = 0.5 * (a + b)
        m1 = torque_at(switching_times['M1'], torque_values['M1'], mid)
        m2 = torque_at(switching_times['M2'], torque_values['M2'], mid)
        acc = ((m1 - m2) / inertia1, m2 / p.inertia2)
        h = b - a
        for i in range(2):
            x[i] += v[i] * h + 0.5 * acc[i] * h * h
            v[i] += acc[i] * h
        log.append((b, tuple(x), tuple(v)))
    if record:
        return x, v, log
    return x, v


def peak_velocities(parameters, start, plan):
    """Max |velocity| at the switching instants of the independent integration."""
    _, _, log = integrate(parameters, start, plan.switching_times, plan.torque_values,
                          plan.T, record=True)
    w = [max(abs(entry[2][i]) for entry in log) for i in range(2)]
    return w


def near(actual, expected, rel=1e-6, atol=0.0):
    """
    ``actual == pytest.approx(expected, rel=rel, abs=atol)`` for numbers and sequences.

    a == e or |a - e| <= max(rel |e|, atol) for each pair, as pytest.approx,
    without its cost (20-50 us a call) in loops over thousands of targets.
    """
    if not hasattr(expected, '__len__'):
        actual, expected = (actual,), (expected,)
    return len(actual) == len(expected) and all(
        a == e or abs(a - e) <= max(rel * abs(e), atol) for a, e in zip(actual, expected))


def close(a, b, tol):
    """Componentwise |a - b| <= tol."""
    return near(a, b, rel=0.0, atol=tol)
