"""Run-lengths along the scan lines and blob formation (report section 3.1).

Scan lines sample the segmented grid: a vertical scan line every 4th column (samples every 2nd
row) and a horizontal one every 2nd row (samples every 4th column). Runs are maximal stretches of
one colour along a scan line. Vertical runs merge into HorizontalBlobs and horizontal runs into
VerticalBlobs: a run is linked to the run of the same colour on the next scan line that overlaps
it most, when their lengths are similar, and the chains of links are the blobs.

Blob coordinates use the scan-line axis as x and the along-line axis as y (pixels): for
HorizontalBlobs x is the column and y the row, for VerticalBlobs x is the row and y the column.
Each blob has its start and end points (xs, ys), (xe, ye), start and end slopes (dy/dx over a few
runs) and the rate of change of slope across the blob.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Runs:
    """Run-lengths of one colour along scan lines; one array entry per run."""

    line: np.ndarray
    """Scan line index."""
    start: np.ndarray
    """First sample along the line."""
    end: np.ndarray
    """Last sample along the line (inclusive)."""
    colour: np.ndarray
    prev_colour: np.ndarray
    """Colour of the run before it on the same line (255 at the line start)."""
    next_colour: np.ndarray
    """Colour of the run after it (255 at the line end)."""
    line_step: int
    """Pixels between scan lines."""
    sample_step: int
    """Pixels between samples along a line."""
    vertical: bool
    """True for vertical scan lines (x = column, y = row)."""

    def __len__(self) -> int:
        return len(self.line)

    def select(self, mask: np.ndarray) -> Runs:
        return Runs(self.line[mask], self.start[mask], self.end[mask], self.colour[mask],
                    self.prev_colour[mask], self.next_colour[mask], self.line_step, self.sample_step,
                    self.vertical)

    @property
    def x(self) -> np.ndarray:
        """Scan-line coordinate (px)."""
        return self.line * self.line_step

    @property
    def y_start(self) -> np.ndarray:
        return self.start * self.sample_step

    @property
    def y_end(self) -> np.ndarray:
        """Last pixel covered along the line (the run's last sample stands for sample_step pixels)."""
        return self.end * self.sample_step + (self.sample_step - 1)

    @property
    def y_centre(self) -> np.ndarray:
        return (self.y_start + self.y_end) * 0.5

    @property
    def length(self) -> np.ndarray:
        """Run length in pixels along the line."""
        return (self.end - self.start + 1) * self.sample_step


def run_lengths(lines: np.ndarray, line_step: int, sample_step: int, vertical: bool) -> Runs:
    """Runs of equal value along axis 1 of `lines` (scan lines x samples)."""
    n_lines, n = lines.shape
    flat = np.ascontiguousarray(lines).reshape(-1)
    change = np.empty(flat.shape, dtype=bool)
    change[0] = True
    np.not_equal(flat[1:], flat[:-1], out=change[1:])
    change[::n] = True
    starts = np.flatnonzero(change)
    ends = np.empty_like(starts)
    ends[:-1] = starts[1:] - 1
    ends[-1] = flat.size - 1
    line = starts // n
    start = starts - line * n
    end = ends - line * n
    colour = flat[starts]
    first = start == 0
    last = end == n - 1
    prev_c = np.empty_like(colour)
    prev_c[1:] = colour[:-1]
    prev_c[first] = 255
    next_c = np.empty_like(colour)
    next_c[:-1] = colour[1:]
    next_c[last] = 255
    return Runs(line.astype(np.int32), start.astype(np.int32), end.astype(np.int32), colour, prev_c, next_c,
                line_step, sample_step, vertical)


def scan_runs(grid: np.ndarray, row_step: int = 2, col_step: int = 4, vertical: bool = True,
              horizontal: bool = True) -> tuple[Runs | None, Runs | None]:
    """(vertical runs, horizontal runs) of a segmented scan grid (rows x columns of samples);
    either may be skipped (None)."""
    v = run_lengths(grid.T, col_step, row_step, True) if vertical else None
    h = run_lengths(grid, row_step, col_step, False) if horizontal else None
    return v, h


@dataclass
class Blobs:
    """Blobs formed from runs; arrays with one entry per blob."""

    colour: np.ndarray
    n_runs: np.ndarray
    xs: np.ndarray
    ys: np.ndarray
    xe: np.ndarray
    ye: np.ndarray
    slope_start: np.ndarray
    slope_end: np.ndarray
    slope_rate: np.ndarray
    """Rate of change of slope across the blob (d2y/dx2)."""
    x_min: np.ndarray
    x_max: np.ndarray
    y_min: np.ndarray
    y_max: np.ndarray
    thickness: np.ndarray
    """Mean run length (px)."""
    area: np.ndarray
    """Pixels covered (run lengths times the scan-line spacing)."""
    runs: Runs
    """The runs, reordered so each blob's runs are contiguous and ordered along x."""
    offsets: np.ndarray
    """Index of each blob's first run in `runs` (length n_blobs + 1)."""
    from_vertical_runs: bool
    """True for HorizontalBlobs (x = column, y = row)."""
    _centres: tuple[np.ndarray, np.ndarray] | None = field(default=None, init=False, repr=False, compare=False)

    def __len__(self) -> int:
        return len(self.colour)

    def run_centres(self) -> tuple[np.ndarray, np.ndarray]:
        """Centres (x, y) of all runs, in blob coordinates (computed once)."""
        if self._centres is None:
            r = self.runs
            ss = r.sample_step
            self._centres = ((r.line * r.line_step).astype(float), (r.start * ss + (r.end * ss + (ss - 1))) * 0.5)
        return self._centres

    def run_slice(self, i: int) -> slice:
        return slice(int(self.offsets[i]), int(self.offsets[i + 1]))

    def points(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """Run centres (x, y) of blob i, in blob coordinates."""
        a, b = int(self.offsets[i]), int(self.offsets[i + 1])
        x, y = self.run_centres()
        return x[a:b], y[a:b]

    def centres_image(self, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Image (u, v) centres of the pixel boxes (`bbox_image`) of blobs `idx`."""
        step = self.runs.line_step
        x0, x1 = self.x_min[idx].astype(float), self.x_max[idx].astype(float) + step - 1
        y0, y1 = self.y_min[idx].astype(float), self.y_max[idx].astype(float)
        cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
        return (cx, cy) if self.from_vertical_runs else (cy, cx)

    def to_image(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Blob coordinates to image (u, v)."""
        return (x, y) if self.from_vertical_runs else (y, x)

    def bbox_image(self, i: int) -> tuple[float, float, float, float]:
        """(u0, v0, u1, v1) pixel box of blob i (inclusive)."""
        step = self.runs.line_step
        x0, x1 = float(self.x_min[i]), float(self.x_max[i]) + step - 1
        y0, y1 = float(self.y_min[i]), float(self.y_max[i])
        return (x0, y0, x1, y1) if self.from_vertical_runs else (y0, x0, y1, x1)


def _empty_blobs(runs: Runs) -> Blobs:
    z = np.zeros(0)
    zi = np.zeros(0, dtype=np.int64)
    return Blobs(zi, zi, z, z, z, z, z, z, z, z, z, z, z, z, z, runs.select(np.zeros(len(runs), bool)),
                 np.zeros(1, dtype=np.int64), runs.vertical)


def form_blobs(runs: Runs, colours: tuple[int, ...] | None = None, width_ratio: float = 0.5,
               width_slack: int = 2, slope_span: int = 2) -> Blobs:
    """Merge runs on adjacent scan lines into blobs by overlap and length similarity.

    `colours` selects the run colours to use (all when None). Two runs are similar when the shorter
    is at least `width_ratio` of the longer or they differ by at most `width_slack` samples.
    Slopes are measured across `slope_span` runs at each end.
    """
    if colours is not None:
        runs = runs.select(np.isin(runs.colour, colours))
    n = len(runs)
    if n == 0:
        return _empty_blobs(runs)
    # order by (colour, line, start); ends are then ordered too within one (colour, line)
    order = np.lexsort((runs.start, runs.line, runs.colour))
    runs = runs.select(order)
    colour = runs.colour.astype(np.int64)
    line = runs.line.astype(np.int64)
    start = runs.start.astype(np.int64)
    end = runs.end.astype(np.int64)
    span = int(max(end.max(), 1)) + 2
    n_lines = int(line.max()) + 2
    group = colour * n_lines + line
    key_end = group * span + end
    # first run on the next line (same colour) whose end reaches this run's start
    j = np.searchsorted(key_end, (group + 1) * span + start, side="left")
    best_j = np.full(n, -1, dtype=np.int64)
    best_ov = np.zeros(n, dtype=np.int64)
    for k in (0, 1):
        jj = np.minimum(j + k, n - 1)
        ok = (j + k < n) & (group[jj] == group + 1) & (start[jj] <= end)
        ov = np.minimum(end, end[jj]) - np.maximum(start, start[jj]) + 1
        better = ok & (ov > best_ov)
        best_j[better] = jj[better]
        best_ov[better] = ov[better]
    src = np.flatnonzero(best_j >= 0)
    dst = best_j[src]
    len_a = end[src] - start[src] + 1
    len_b = end[dst] - start[dst] + 1
    similar = (np.minimum(len_a, len_b) >= width_ratio * np.maximum(len_a, len_b)) | (np.abs(len_a - len_b) <= width_slack)
    src, dst, ov = src[similar], dst[similar], best_ov[src[similar]]
    # one predecessor per run: the one with most overlap
    if len(dst):
        pick = np.lexsort((-ov, dst))
        dst_sorted = dst[pick]
        first = np.ones(len(pick), dtype=bool)
        first[1:] = dst_sorted[1:] != dst_sorted[:-1]
        src, dst = src[pick[first]], dst_sorted[first]
    parent = np.arange(n, dtype=np.int64)
    parent[dst] = src
    if len(dst):
        # pointer jumping: chains are at most one run per scan line long
        for _ in range(int(n_lines).bit_length() + 1):
            nxt = parent[parent]
            if (nxt == parent).all():
                break
            parent = nxt
    is_root = parent == np.arange(n)
    root_index = np.cumsum(is_root) - 1
    blob_of_run = root_index[parent]
    # regroup runs by blob, along x
    order = np.lexsort((line, blob_of_run))
    runs = runs.select(order)
    blob_sorted = blob_of_run[order]
    n_blobs = int(blob_sorted[-1]) + 1
    counts = np.bincount(blob_sorted, minlength=n_blobs)
    offsets = np.zeros(n_blobs + 1, dtype=np.int64)
    np.cumsum(counts, out=offsets[1:])
    first_i = offsets[:-1]
    last_i = offsets[1:] - 1
    x = runs.x.astype(float)
    y_start, y_end = runs.y_start, runs.y_end
    y = ((y_start + y_end) * 0.5).astype(float)  # runs.y_centre
    length = runs.length.astype(float)
    k = np.minimum(slope_span, counts - 1)
    a_s, b_s = first_i, first_i + k
    a_e, b_e = last_i - k, last_i
    dx_s = np.maximum(x[b_s] - x[a_s], 1e-9)
    dx_e = np.maximum(x[b_e] - x[a_e], 1e-9)
    slope_s = np.where(k > 0, (y[b_s] - y[a_s]) / dx_s, 0.0)
    slope_e = np.where(k > 0, (y[b_e] - y[a_e]) / dx_e, 0.0)
    mid_s = (x[a_s] + x[b_s]) / 2
    mid_e = (x[a_e] + x[b_e]) / 2
    curved = (counts >= 2 * slope_span + 1) & (mid_e > mid_s)
    rate = np.where(curved, (slope_e - slope_s) / np.maximum(mid_e - mid_s, 1e-9), 0.0)
    y0 = y_start.astype(float)
    y1 = y_end.astype(float)
    return Blobs(
        colour=runs.colour[first_i].astype(np.int64),
        n_runs=counts,
        xs=x[first_i], ys=y[first_i], xe=x[last_i], ye=y[last_i],
        slope_start=slope_s, slope_end=slope_e, slope_rate=rate,
        x_min=x[first_i], x_max=x[last_i],
        y_min=np.minimum.reduceat(y0, first_i), y_max=np.maximum.reduceat(y1, first_i),
        thickness=np.add.reduceat(length, first_i) / counts,
        area=np.add.reduceat(length, first_i) * runs.line_step,
        runs=runs, offsets=offsets, from_vertical_runs=runs.vertical,
    )
