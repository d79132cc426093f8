"""The domain pictures: the labelled boundary curves of Fig. 4 and Fig. 5."""

import numpy as np
from parameter_sets import CASE_A, CASE_B, WEAK_DRIVE1
import pytest

from twolink_reach_ros.viz.pictures import boundary_pieces, draw_domain


def residual(p, piece):
    """How far the piece's points are from the paper's closed-form curve."""
    x, y = piece['points'].T
    J, I2, M, a1, a2 = p.J, p.I2, p.M, p.a1, p.a2
    region, limit, side = piece['region'], piece['limit'], piece['side']
    if (region, limit) == (1, 0):                       # parabola (4.14)
        return y - (M * x ** 2 / (I2 * a1 ** 2) - J * x / I2)
    if (region, limit) == (2, 0) and side > 0:           # (4.25)
        return x - (-I2 * (M + 1) * y / J + 2 * a1 * M / (M - 1) * np.sqrt(I2 * y))
    if (region, limit) == (2, 0) and side < 0:           # (4.26)
        return x - (I2 * (M - 1) * y / J - 2 * a1 * M / (M + 1) * np.sqrt(I2 * y))
    if (region, limit) == (2, 1):                        # line (4.27)
        return y - I2 * a2 ** 2
    root = np.sqrt(np.maximum(a2 ** 2 * I2 ** 2 - I2 * np.abs(y), 0))   # (4.17)
    plus = M / J * (a2 * I2 + root) ** 2 - I2 * y / J
    minus = M / J * (a2 * I2 - root) ** 2 - I2 * y / J
    return np.minimum(np.abs(x - plus), np.abs(x - minus))


@pytest.mark.parametrize('p, expected', [
    # Fig. 4: (1) the parabola (4.14), (2) and (3) the curves (4.25), (4.26)
    (CASE_A, [(1, 0, 0), (2, 0, 1), (2, 0, -1)]),
    # Fig. 5: (1) the curves (4.17), (2) the line phi2 = I2 a2^2
    (CASE_B, [(1, 1, 0), (2, 1, 0)]),
])
def test_boundary_curves_are_the_papers(p, expected):
    pieces = boundary_pieces(p)
    assert [(q['region'], q['limit'], q['side']) for q in pieces] == expected
    assert [q['label'] for q in pieces] == [f'({i})' for i in range(1, len(expected) + 1)]
    scale = np.abs(np.concatenate([q['points'] for q in pieces])).max()
    for piece in pieces:
        # interior points of each piece lie on its closed-form curve
        inner = dict(piece, points=piece['points'][1:-1])
        assert np.abs(residual(p, inner)).max() < 1e-9 * scale


# case (A) is drawn through the command line (test_cli's test_domain_picture)
@pytest.mark.parametrize('p', [CASE_B, WEAK_DRIVE1])
def test_picture_is_written(tmp_path, p):
    out = tmp_path / 'd.png'
    draw_domain(p, out, goals=[('g1', (0.1, 0.1), True), ('g2', (1.0, -1.0), False)])
    data = out.read_bytes()
    assert data[:4] == b'\x89PNG' and len(data) > 20_000
