"""Colour-table segmentation of YUYV frames (report section 3, Table 1).

The table maps a (Y, U, V) triple, each quantized to 6 bits, to a colour class. It is stored in
**VUY order** (`table[v >> 2, u >> 2, y >> 2]`): the two pixels of a YUYV pair share U and V, so
their entries sit next to each other. Pixel pairs are read as one little-endian 32-bit word
`Y0 | U << 8 | Y1 << 16 | V << 24`, from which both table indices follow with shifts and masks.

Three whole-frame variants reproduce the report's Table 1: `segment_naive` (a YUV-ordered table
and one read per channel), `segment_vuy` (VUY table, one read per channel) and `segment_paired`
(VUY table, 32-bit pair reads). The pipeline itself segments only the scan grid (`segment_grid`)
and small full-resolution windows (`segment_window`).
"""

from __future__ import annotations

import hashlib
import io
from enum import IntEnum
from pathlib import Path

import numpy as np

BITS = 6
SIZE = 1 << BITS
SHIFT = 8 - BITS
MASK = SIZE - 1
DEFAULT_TABLE_PATH = Path(__file__).resolve().parent / "data" / "colortable.npy"


class Colour(IntEnum):
    """Colour classes of the segmentation."""

    UNKNOWN = 0
    GREEN = 1
    WHITE = 2
    ORANGE = 3
    YELLOW = 4
    BLUE = 5
    PINK = 6
    ROBOT_BLUE = 7


COLOUR_NAMES = {c.value: c.name.lower() for c in Colour}
N_COLOURS = len(Colour)

COLOUR_DISPLAY_BGR = {
    Colour.UNKNOWN: (60, 60, 60),
    Colour.GREEN: (0, 160, 0),
    Colour.WHITE: (255, 255, 255),
    Colour.ORANGE: (0, 128, 255),
    Colour.YELLOW: (0, 255, 255),
    Colour.BLUE: (255, 200, 0),
    Colour.PINK: (180, 80, 255),
    Colour.ROBOT_BLUE: (160, 0, 0),
}
"""Colours used to draw segmented pixels in overlays."""


def frame_bytes(frame: bytes | bytearray | memoryview | np.ndarray, width: int = 640, height: int = 480) -> np.ndarray:
    """A YUYV frame as a (height, 2 * width) uint8 array (no copy when possible)."""
    if isinstance(frame, np.ndarray):
        a = frame
    else:
        a = np.frombuffer(frame, dtype=np.uint8)
    if a.size != width * height * 2:
        raise ValueError(f"a {width}x{height} YUYV frame has {width * height * 2} bytes, got {a.size}")
    return np.ascontiguousarray(a, dtype=np.uint8).reshape(height, width * 2)


def frame_words(frame, width: int = 640, height: int = 480) -> np.ndarray:
    """A YUYV frame as (height, width / 2) little-endian uint32 words Y0 | U<<8 | Y1<<16 | V<<24."""
    return frame_bytes(frame, width, height).view("<u4")


class ColourTable:
    """A 64^3 colour table in VUY order."""

    def __init__(self, vuy: np.ndarray):
        vuy = np.ascontiguousarray(vuy, dtype=np.uint8)
        if vuy.shape != (SIZE, SIZE, SIZE):
            raise ValueError(f"colour table must have shape {(SIZE,) * 3}, got {vuy.shape}")
        if vuy.max(initial=0) >= N_COLOURS:
            raise ValueError("colour table holds values that are not colour classes")
        self.vuy = vuy
        self.flat = vuy.reshape(-1)
        self._yuv_flat: np.ndarray | None = None

    # ---- files ---------------------------------------------------------------------------
    @classmethod
    def load(cls, path: str | Path = DEFAULT_TABLE_PATH) -> ColourTable:
        path = Path(path)
        if not path.exists():
            raise FileNotFoundError(f"colour table {path} does not exist (build one with `spl colortable build`)")
        return cls(np.load(path, allow_pickle=False))

    def save(self, path: str | Path) -> None:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(self.to_bytes())

    def to_bytes(self, compressed: bool = False) -> bytes:
        """The table as the bytes of a `.npy` file (what `save` writes), or with `compressed` of a
        compressed `.npz` archive holding it as `vuy` (what log attachments hold: about 3 KB
        instead of 256 KB)."""
        buf = io.BytesIO()
        if compressed:
            np.savez_compressed(buf, vuy=self.vuy)
        else:
            np.save(buf, self.vuy, allow_pickle=False)
        return buf.getvalue()

    @classmethod
    def from_bytes(cls, data: bytes) -> ColourTable:
        """A table from the bytes of a `.npy` file or of a `.npz` archive holding it as `vuy`."""
        try:
            loaded = np.load(io.BytesIO(data), allow_pickle=False)
            if isinstance(loaded, np.lib.npyio.NpzFile):
                with loaded:
                    if "vuy" not in loaded.files:
                        raise ValueError("the archive holds no 'vuy' array")
                    loaded = loaded["vuy"]
            return cls(loaded)
        except (OSError, ValueError, EOFError) as exc:
            raise ValueError(f"not a colour table ({exc})") from None

    @property
    def sha256(self) -> str:
        """Digest of the table's `.npy` bytes (names the table in logs)."""
        return hashlib.sha256(self.to_bytes()).hexdigest()

    # ---- single lookups ---------------------------------------------------------------------
    def classify(self, y, u, v) -> np.ndarray:
        """Classes of (Y, U, V) values (arrays or scalars, 0..255)."""
        y, u, v = (np.asarray(a, dtype=np.int64) >> SHIFT for a in (y, u, v))
        return self.flat[(v << (2 * BITS)) | (u << BITS) | y]

    # ---- scan-grid and window segmentation (the pipeline) ------------------------------------
    def segment_grid(self, words: np.ndarray, row_step: int = 2, col_step: int = 4) -> np.ndarray:
        """Classes of the scan grid: every `row_step`-th row, every `col_step`-th column (even).

        One 32-bit read per grid pixel (its Y0 and the pair's U, V).
        """
        w = words[::row_step, :: col_step // 2]
        idx = ((w >> 26) << (2 * BITS)) | (((w >> 10) & MASK) << BITS) | ((w >> 2) & MASK)
        return self.flat[idx]

    def segment_window(self, words: np.ndarray, row0: int, row1: int, col0: int, col1: int) -> np.ndarray:
        """Full-resolution classes of rows row0..row1-1 and columns col0..col1-1 (paired reads)."""
        c0, c1 = col0 // 2, (col1 + 1) // 2
        out = self.segment_paired(words[row0:row1, c0:c1])
        return out[:, col0 - 2 * c0: col1 - 2 * c0]

    # ---- whole-frame variants (Table 1) ---------------------------------------------------------
    def segment_paired(self, words: np.ndarray) -> np.ndarray:
        """VUY table, one 32-bit read per pixel pair: (rows, 2 * cols) classes."""
        base = ((words >> 26) << (2 * BITS)) | (((words >> 10) & MASK) << BITS)
        idx = np.empty(words.shape + (2,), dtype=np.uint32)
        np.bitwise_or(base, (words >> 2) & MASK, out=idx[..., 0])
        np.bitwise_or(base, (words >> 18) & MASK, out=idx[..., 1])
        return self.flat[idx].reshape(words.shape[0], -1)

    def segment_vuy(self, frame: np.ndarray) -> np.ndarray:
        """VUY table, one read per channel (Y0, U, Y1, V separately)."""
        y0 = frame[:, 0::4].astype(np.uint32)
        u = frame[:, 1::4].astype(np.uint32)
        y1 = frame[:, 2::4].astype(np.uint32)
        v = frame[:, 3::4].astype(np.uint32)
        idx = np.empty(y0.shape + (2,), dtype=np.uint32)
        idx[..., 0] = ((v >> SHIFT) << (2 * BITS)) | ((u >> SHIFT) << BITS) | (y0 >> SHIFT)
        idx[..., 1] = ((v >> SHIFT) << (2 * BITS)) | ((u >> SHIFT) << BITS) | (y1 >> SHIFT)
        return self.flat[idx].reshape(frame.shape[0], -1)

    @property
    def yuv_flat(self) -> np.ndarray:
        """The same table in YUV order (`[y, u, v]`), flattened."""
        if self._yuv_flat is None:
            self._yuv_flat = np.ascontiguousarray(self.vuy.transpose(2, 1, 0)).reshape(-1)
        return self._yuv_flat

    def segment_naive(self, frame: np.ndarray) -> np.ndarray:
        """YUV-ordered table, one read per channel: the report's unoptimized baseline."""
        table = self.yuv_flat
        y0 = frame[:, 0::4].astype(np.uint32)
        u = frame[:, 1::4].astype(np.uint32)
        y1 = frame[:, 2::4].astype(np.uint32)
        v = frame[:, 3::4].astype(np.uint32)
        idx = np.empty(y0.shape + (2,), dtype=np.uint32)
        idx[..., 0] = ((y0 >> SHIFT) << (2 * BITS)) | ((u >> SHIFT) << BITS) | (v >> SHIFT)
        idx[..., 1] = ((y1 >> SHIFT) << (2 * BITS)) | ((u >> SHIFT) << BITS) | (v >> SHIFT)
        return table[idx].reshape(frame.shape[0], -1)
