"""The domain pictures: the labelled boundary curves of Fig. 4 and Fig. 5."""

import re

from matplotlib.colors import to_rgb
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


# case (A) is drawn through the command line (test_the_pictures_of_the_docs_are_current)
@pytest.mark.parametrize('p', [CASE_B, WEAK_DRIVE1])
def test_picture_is_written(tmp_path, p):
    out = tmp_path / 'd.png'
    draw_domain(p, out, goals=[('g1', (0.1, 0.1), True), ('g2', (1.0, -1.0), False)])
    data = out.read_bytes()
    assert data[:4] == b'\x89PNG' and len(data) > 20_000


#: The demo's goals as it marks them: displacement from each goal's start (rad), in R(M*)?
DEMO_MARKS = [('phi1-reachable', (0.8, 1.0), True), ('phi2-reachable', (0.2, 4.0), True),
              ('outside-link1-too-fast', (2.0, -2.0), False),
              ('phi2-downwards', (0.4, -3.0), True), ('outside-both-too-fast', (0.0, 12.0), False),
              ('to-be-preempted', (-1.2, -2.0), False), ('to-be-stopped', (1.0, -1.4), False)]


def drawn(p, goals=()):
    """Draw the domain picture as the CLI and the demo do; return its Figure, rendered."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    import tempfile
    figures = []
    save = Figure.savefig

    def keep(figure, *args, **kwargs):
        figures.append(figure)
        return save(figure, *args, **kwargs)
    with pytest.MonkeyPatch.context() as patch, tempfile.TemporaryDirectory() as folder:
        patch.setattr(Figure, 'savefig', keep)
        draw_domain(p, f'{folder}/d.png', goals=goals)
    figure = figures[0]
    if not isinstance(figure.canvas, FigureCanvasAgg):
        FigureCanvasAgg(figure)
    figure.canvas.draw()
    return figure


_DRAWN = {}


def drawn_once(name):
    """Return the Figure of case (A) with the demo goals or of case (B), drawn once a run."""
    if name not in _DRAWN:
        _DRAWN[name] = drawn(*{'A': (CASE_A, DEMO_MARKS), 'B': (CASE_B, [])}[name])
    return _DRAWN[name]


def _extent(text, renderer):
    patch = text.get_bbox_patch()
    return (patch or text).get_window_extent(renderer)


def _overlap(a, b):
    return min(a.x1, b.x1) - max(a.x0, b.x0) > 0.5 and min(a.y1, b.y1) - max(a.y0, b.y0) > 0.5


@pytest.mark.parametrize('case', ['A', 'B'])
def test_labels_hide_no_marker_and_no_label_and_stay_in_the_picture(case):
    from matplotlib.transforms import Bbox
    from twolink_reach_ros.core.domain import phi0_endpoints
    p, goals = {'A': (CASE_A, DEMO_MARKS), 'B': (CASE_B, [])}[case]
    figure = drawn_once(case)
    renderer = figure.canvas.get_renderer()
    ax = figure.axes[0]
    frame = ax.get_window_extent(renderer)
    texts = {text.get_text(): _extent(text, renderer) for text in ax.texts}
    names = [name for name, _ in phi0_endpoints(p).values()]
    expected = ({g[0] for g in goals} | set(names) | {n + "'" for n in names}
                | {piece['label'] + prime for piece in boundary_pieces(p) for prime in ('', "'")})
    assert expected <= set(texts)
    # every label inside the axes (none clipped at an edge) and none on another
    for text, box in texts.items():
        assert frame.x0 <= box.x0 and box.x1 <= frame.x1 and frame.y0 <= box.y0 and \
            box.y1 <= frame.y1, text
    items = sorted(texts.items())
    for i, (a, box) in enumerate(items):
        for b, other in items[i + 1:]:
            assert not _overlap(box, other), (a, b)
    # no label on a marker, and each goal's label nearer its own star than any other
    scale = figure.dpi / 72.0
    markers = [(name, xy, 13) for name, xy, _ in goals] + [
        (name + prime, (sign * point[0], sign * point[1]), 5)
        for name, point in phi0_endpoints(p).values() for sign, prime in ((1, ''), (-1, "'"))]
    legend = ax.get_legend().get_window_extent(renderer)
    for name, xy, size in markers:
        x, y = ax.transData.transform(xy)
        half = size * scale / 2
        box = Bbox.from_extents(x - half, y - half, x + half, y + half)
        assert not _overlap(box, legend), name
        for text, extent in texts.items():
            assert not _overlap(box, extent), (text, name)
    for name, _, _ in goals:
        box = texts[name]
        distances = {}
        for other, xy, _ in markers[:len(goals)]:
            x, y = ax.transData.transform(xy)
            distances[other] = np.hypot(max(box.x0 - x, 0, x - box.x1),
                                        max(box.y0 - y, 0, y - box.y1))
        assert min(distances, key=distances.get) == name, (name, distances)
    # the half-lines' names: dark on a light box, readable on the dark colour map
    for text in ax.texts:
        if 'Phi_0' in text.get_text():
            patch = text.get_bbox_patch()
            assert patch is not None and np.mean(patch.get_facecolor()[:3]) > 0.8
            assert np.mean(to_rgb(text.get_color())) < 0.3
    # the legend names no point that is not drawn
    for text in ax.get_legend().get_texts():
        for letter in re.findall(r'\b([A-D])\b', text.get_text()):
            assert letter in names, text.get_text()


def test_no_blank_cells_between_the_green_set_and_the_colour_map():
    figure = drawn_once('A')
    renderer = figure.canvas.get_renderer()
    ax = figure.axes[0]
    pixels = np.asarray(figure.canvas.buffer_rgba())[:, :, :3]
    height = pixels.shape[0]
    blank = np.all(pixels == 255, axis=2)
    keep = np.zeros_like(blank)
    frame = ax.get_window_extent(renderer)
    keep[int(height - frame.y1) + 2:int(height - frame.y0) - 2,
         int(frame.x0) + 2:int(frame.x1) - 2] = True
    # labels and the legend have white boxes of their own
    for artist in list(ax.texts) + [ax.get_legend()]:
        box = _extent(artist, renderer) if artist in ax.texts else \
            artist.get_window_extent(renderer)
        keep[int(height - box.y1) - 1:int(height - box.y0) + 2,
             int(box.x0) - 1:int(box.x1) + 2] = False
    assert np.count_nonzero(blank & keep) == 0


def test_the_pictures_of_the_docs_are_current():
    # docs/run-preempting.png once showed a red star and 'T* 5.756 s' where the demo drew
    # an orange one and 'T_unconstr 5.714 s': every picture of the pages is drawn again by
    # its command and must have the same pixels as its file
    from importlib.machinery import SourceFileLoader
    from pathlib import Path
    import types
    root = Path(__file__).resolve().parents[1]
    loader = SourceFileLoader('update_pictures', str(root / 'tools' / 'update-pictures'))
    tool = types.ModuleType(loader.name)
    tool.__file__ = loader.path
    loader.exec_module(tool)
    shown = set()
    for page in [root / 'README.md', *root.glob('docs/*.md')]:
        for target in re.findall(r'!\[[^\]]*\]\(([^)]+\.png)\)', page.read_text()):
            shown.add((page.parent / target).resolve().relative_to(root).as_posix())
    assert shown and shown <= set(tool.PICTURES), 'a picture that no command draws'
    assert tool.check() == [], 'run tools/update-pictures'
