"""Run-lengths along scan lines and their merging into blobs."""

from __future__ import annotations

import numpy as np

from agent.vision.blobs import form_blobs, run_lengths, scan_runs
from agent.vision.colortable import Colour

G, W, O = Colour.GREEN, Colour.WHITE, Colour.ORANGE


def test_run_lengths_of_one_line_with_neighbour_colours():
    runs = run_lengths(np.array([[G, G, W, W, W, G, O]], dtype=np.uint8), line_step=4, sample_step=2, vertical=True)
    assert runs.start.tolist() == [0, 2, 5, 6]
    assert runs.end.tolist() == [1, 4, 5, 6]
    assert runs.colour.tolist() == [G, W, G, O]
    assert runs.prev_colour.tolist() == [255, G, W, G]
    assert runs.next_colour.tolist() == [W, G, O, 255]
    assert runs.length.tolist() == [4, 6, 2, 2]


def test_runs_do_not_cross_scan_lines():
    grid = np.array([[W, W], [W, W]], dtype=np.uint8)
    runs = run_lengths(grid, 2, 4, False)
    assert runs.line.tolist() == [0, 1]
    assert runs.start.tolist() == [0, 0]


def _grid_with(rows_by_col: dict[int, tuple[int, int]], colour=W, shape=(60, 40)) -> np.ndarray:
    g = np.full(shape, G, dtype=np.uint8)
    for c, (r0, r1) in rows_by_col.items():
        g[r0:r1 + 1, c] = colour
    return g


def test_vertical_runs_on_adjacent_columns_merge_into_one_horizontal_blob():
    # a horizontal stripe rising by one sample per column: columns 5..14
    g = _grid_with({c: (30 - (c - 5), 32 - (c - 5)) for c in range(5, 15)})
    vertical, _ = scan_runs(g)
    blobs = form_blobs(vertical, (W,))
    assert len(blobs) == 1
    assert blobs.n_runs[0] == 10
    assert blobs.xs[0] == 5 * 4 and blobs.xe[0] == 14 * 4
    # rows go up by 2 px per 4 px column: slope -0.5 everywhere, no curvature
    assert blobs.slope_start[0] == -0.5 and blobs.slope_end[0] == -0.5
    assert abs(blobs.slope_rate[0]) < 1e-9
    assert blobs.ys[0] == (30 + 32) + 0.5


def test_width_dissimilar_or_disjoint_runs_start_new_blobs():
    cols = {c: (20, 21) for c in range(0, 5)}
    cols.update({c: (10, 40) for c in range(5, 8)})  # suddenly much thicker: another blob
    cols.update({c: (50, 51) for c in range(8, 11)})  # no overlap: another blob
    g = _grid_with(cols)
    vertical, _ = scan_runs(g)
    blobs = form_blobs(vertical, (W,))
    assert sorted(blobs.n_runs.tolist()) == [3, 3, 5]


def test_colours_never_merge_and_selection_filters():
    g = _grid_with({c: (10, 12) for c in range(0, 6)})
    g[10:13, 6:12] = O
    vertical, _ = scan_runs(g)
    all_blobs = form_blobs(vertical, (W, O))
    assert sorted(zip(all_blobs.colour.tolist(), all_blobs.n_runs.tolist())) == [(W, 6), (O, 6)]
    assert len(form_blobs(vertical, (O,))) == 1


def test_horizontal_runs_form_vertical_blobs_with_image_boxes():
    g = np.full((60, 40), G, dtype=np.uint8)
    g[5:25, 10:12] = Colour.YELLOW  # a post: rows 10..49 px, columns 40..47 px
    _, horizontal = scan_runs(g)
    blobs = form_blobs(horizontal, (Colour.YELLOW,))
    assert len(blobs) == 1 and blobs.n_runs[0] == 20
    u0, v0, u1, v1 = blobs.bbox_image(0)
    assert (u0, v0, u1, v1) == (40.0, 10.0, 47.0, 49.0)
    assert blobs.thickness[0] == 8.0


def test_curved_blob_has_rate_of_change_of_slope():
    cols = {c: (int(round(0.05 * (c - 10) ** 2)) + 5, int(round(0.05 * (c - 10) ** 2)) + 6) for c in range(0, 21)}
    g = _grid_with(cols)
    vertical, _ = scan_runs(g)
    blobs = form_blobs(vertical, (W,))
    i = int(np.argmax(blobs.n_runs))
    assert blobs.n_runs[i] >= 15
    assert blobs.slope_start[i] < 0 < blobs.slope_end[i]
    assert blobs.slope_rate[i] > 0
