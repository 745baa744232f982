"""The paper's CNN evaluated with its convolutions shared over a whole lattice image.

:class:`SharedCNN` holds the weights of an offset-invariant
:class:`~travlib.classify.TraversabilityNet` as numpy arrays (picklable: Dask
workers get a copy) and evaluates, on one lattice image ``L[j, i]`` (heights
sampled on a heading-aligned 0.02 m lattice, see :mod:`travlib.mapping._poses`),
the network on every 60 x 60 window whose corner is listed, for up to four
headings 90 degrees apart.

Why this equals the per-patch network (exactly, up to float rounding)
---------------------------------------------------------------------
* The window of a pose *is* its patch (the lattice is aligned with the heading
  and the robot sits at a lattice half-point), except for the per-patch height
  offset: conv1's kernels sum to zero (``offset_invariant=True``), so the offset
  cancels in conv1 and nothing after it sees it.
* ``valid`` convolutions commute with taking windows: conv1, conv2 and their
  ReLUs are run once over the image, and a window's conv2 output is the 56 x 56
  block at its corner.
* 2 x 2 max pooling inside a patch starts at the patch's corner: windows whose
  corner row (column) is even see the pooling grid of phase 0, odd ones of
  phase 1. The image's conv2 output is pooled in the four phases and conv3 runs
  on each.
* The dense layer is a dot product of each window's 26 x 26 x 5 conv3 block
  (kept channels-last, so a window row is one contiguous run; ``fc1``'s
  columns reordered to match) with ``fc1``'s weights, one GEMM for a batch of
  windows; then ReLU, ``fc2``, the temperature and the softmax.
* A heading ``+ r * 90`` degrees sees the same lattice, its patch being
  ``numpy.rot90(window, r)``: the image is rotated by ``r`` quarter turns and
  the window corners follow (:func:`rotated_corners`).

The convolutions are numba kernels vectorised along rows; torch's convolutions
with 5 channels are several times slower here. The GEMM is numpy's BLAS. The
kernels are serial and release the GIL: parallelism comes from running several
(tile, heading) units in threads (:mod:`travlib.mapping._dense`), each a long
stretch of work without barriers, which stays fast when other processes load
the machine (numba's parallel loops with short kernels slowed down by tens of
times there, waiting for descheduled threads at every barrier).
"""

from __future__ import annotations

import threading

import numba
import numpy as np

#: Input side of the network [px] and side of conv3's output [px] (60 -> 58 -> 56 -> 28 -> 26).
WINDOW_PX = 60
FEATURE_PX = 26

#: Windows per GEMM batch: large enough for BLAS efficiency, small enough for the L3 cache.
GEMM_BATCH = 1024


# ------------------------------------------------------------------ kernels
@numba.njit(fastmath=True, cache=True, nogil=True, inline="always")
def _conv_rows(x, w, b, y, acc):  # pragma: no cover - compiled
    """``acc[co] = b[co] + sum_ci conv_valid(x[ci], w[co, ci])`` for output row ``y`` (no ReLU)."""
    co_n, ci_n = w.shape[0], w.shape[1]
    w2 = acc.shape[1]
    for co in range(co_n):
        a = acc[co]
        bias = b[co]
        for xx in range(w2):
            a[xx] = bias
        for ci in range(ci_n):
            for dy in range(3):
                row = x[ci, y + dy]
                k0 = w[co, ci, dy, 0]
                k1 = w[co, ci, dy, 1]
                k2 = w[co, ci, dy, 2]
                for xx in range(w2):
                    a[xx] += k0 * row[xx] + k1 * row[xx + 1] + k2 * row[xx + 2]


@numba.njit(fastmath=True, cache=True, nogil=True)
def _conv3x3_relu(x, w, b, out):  # pragma: no cover - compiled
    """``out[co] = relu(b[co] + sum_ci conv_valid(x[ci], w[co, ci]))``; ``x`` (Ci, H, W)."""
    co_n, w2 = out.shape[0], out.shape[2]
    acc = np.empty((co_n, w2), np.float32)  # contiguous rows: the loops vectorise
    for y in range(out.shape[1]):
        _conv_rows(x, w, b, y, acc)
        for co in range(co_n):
            o = out[co, y]
            a = acc[co]
            for xx in range(w2):
                o[xx] = max(a[xx], 0.0)


@numba.njit(fastmath=True, cache=True, nogil=True)
def _conv3x3_relu_last(x, w, b, out):  # pragma: no cover - compiled
    """:func:`_conv3x3_relu` writing channels-last ``out[y, x, co]`` (one row at a time)."""
    co_n = w.shape[0]
    h2, w2 = out.shape[0], out.shape[1]
    acc = np.empty((co_n, w2), np.float32)
    for y in range(h2):
        _conv_rows(x, w, b, y, acc)
        o = out[y]
        for xx in range(w2):
            for co in range(co_n):
                o[xx, co] = max(acc[co, xx], 0.0)


@numba.njit(fastmath=True, cache=True, nogil=True)
def _pool_phases(x, out):  # pragma: no cover - compiled
    """2 x 2 max pooling of ``x`` (C, H, W) in the four phases: ``out[2 * py + px, c, k, m]``.

    Phase 1 has a row (column) fewer when ``H`` (``W``) is even; the missing
    entries are 0 and never read by a window.
    """
    c_n = x.shape[0]
    h, w = x.shape[1], x.shape[2]
    hp, wp = out.shape[2], out.shape[3]
    t = np.empty(w, np.float32)
    for py in range(2):
        for c in range(c_n):
            for k in range(hp):
                if py + 2 * k + 1 >= h:
                    out[2 * py, c, k] = 0.0
                    out[2 * py + 1, c, k] = 0.0
                    continue
                r0 = x[c, py + 2 * k]
                r1 = x[c, py + 2 * k + 1]
                for j in range(w):  # the max over the two rows, shared by both column phases
                    t[j] = max(r0[j], r1[j])
                for px in range(2):
                    o = out[2 * py + px, c, k]
                    mv = min(wp, (w - px) // 2)
                    for m in range(mv):
                        o[m] = max(t[px + 2 * m], t[px + 2 * m + 1])
                    for m in range(mv, wp):
                        o[m] = 0.0


@numba.njit(cache=True, nogil=True)
def _gather(feat, c_n, phase, row, col, out):  # pragma: no cover - compiled
    """``out[n] = feat[phase[n], row[n]:row[n]+26, col[n]:col[n]+26, :]`` flattened (i, j, c).

    ``feat`` is the channels-last ``(4, H, W, C)`` features viewed as ``(4, H, W * C)``:
    a window row is ``26 * C`` contiguous floats.
    """
    f = FEATURE_PX
    seg = f * c_n
    for n in range(out.shape[0]):
        ph, r0, a = phase[n], row[n], col[n] * c_n
        for i in range(f):  # slice copies: about twice as fast as an element loop here
            out[n, i * seg:(i + 1) * seg] = feat[ph, r0 + i, a:a + seg]


# ------------------------------------------------------------------ geometry
def rotated_corners(rows: np.ndarray, cols: np.ndarray, shape: tuple[int, int], r: int):
    """Corners of windows in ``numpy.rot90(image, r)`` from their corners in ``image``.

    A window ``image[row:row+60, col:col+60]`` becomes
    ``rot90(image, r)[row':row'+60, col':col'+60] == rot90(window, r)``.
    """
    h, w = shape
    s = WINDOW_PX
    r %= 4
    if r == 0:
        return rows, cols
    if r == 1:
        return w - s - cols, rows
    if r == 2:
        return h - s - rows, w - s - cols
    return cols, h - s - rows


# ------------------------------------------------------------------ the engine
class SharedCNN:
    """The paper's CNN (offset-invariant) as numpy weights, evaluated over lattice images.

    Parameters
    ----------
    net : travlib.classify.TraversabilityNet
        An offset-invariant network (its effective conv1 kernels sum to zero).
    temperature : float
        ``P = softmax(logits / temperature)[1]`` (as ``model.predict_proba``).
    """

    def __init__(self, net, temperature: float = 1.0) -> None:
        import torch

        with torch.no_grad():
            def a(t):
                return np.ascontiguousarray(t.detach().cpu().numpy(), dtype=np.float32)

            self.w1 = a(net.conv1_weight())
            self.b1 = a(net.conv1.bias)
            self.w2, self.b2 = a(net.conv2.weight), a(net.conv2.bias)
            self.w3, self.b3 = a(net.conv3.weight), a(net.conv3.bias)
            w_fc1 = a(net.fc1.weight)  # (128, 3380) in (channel, row, column) order
            c = self.w3.shape[0]
            # reordered to (row, column, channel), the order of the channels-last features
            w_fc1 = w_fc1.reshape(-1, c, FEATURE_PX, FEATURE_PX).transpose(0, 2, 3, 1).reshape(len(w_fc1), -1)
            self.fc1_t = np.ascontiguousarray(w_fc1.T)  # (3380, 128)
            self.fc1_b = a(net.fc1.bias)
            w_fc2 = net.fc2.weight.detach().double().cpu().numpy()
            b_fc2 = net.fc2.bias.detach().double().cpu().numpy()
        # only the logit difference matters for a two-class softmax: P = sigmoid((l1 - l0) / T)
        self.head_w = ((w_fc2[1] - w_fc2[0]) / float(temperature)).astype(np.float64)
        self.head_b = float((b_fc2[1] - b_fc2[0]) / float(temperature))
        self.temperature = float(temperature)

    # ---------------------------------------------------------------- buffers
    def __getstate__(self):
        state = dict(self.__dict__)
        state.pop("_tls", None)  # per-thread buffers stay with their process
        return state

    def _buffer(self, name: str, shape: tuple[int, ...]) -> np.ndarray:
        """A float32 array of ``shape`` reused by this thread's later calls.

        Fresh arrays of tens of MB cost page faults that took half the time of the
        convolutions; each thread keeps its own, so threads never share one.
        """
        tls = self.__dict__.setdefault("_tls", threading.local())
        buffers = tls.__dict__.setdefault("buffers", {})
        n = int(np.prod(shape))
        buf = buffers.get(name)
        if buf is None or buf.size < n:
            buf = buffers[name] = np.empty(n + n // 8, np.float32)
        return buf[:n].reshape(shape)

    # ---------------------------------------------------------------- layers
    def features(self, image: np.ndarray) -> np.ndarray:
        """conv3 outputs of the four pooling phases, channels-last ``(4, hp - 2, wp - 2, 5)`` float32.

        ``image`` is ``(H, W)`` float32 without NaN; every window of it lies inside. The
        result lives in a buffer of this thread that the next call overwrites.
        """
        h, w = image.shape
        x = self._buffer("image", (1, h, w))
        np.copyto(x[0], image)
        c1 = self._buffer("conv1", (self.w1.shape[0], h - 2, w - 2))
        _conv3x3_relu(x, self.w1, self.b1, c1)
        c2 = self._buffer("conv2", (self.w2.shape[0], h - 4, w - 4))
        _conv3x3_relu(c1, self.w2, self.b2, c2)
        hp, wp = (h - 4) // 2, (w - 4) // 2  # rows and columns of phase 0 (phase 1 may have one fewer)
        pooled = self._buffer("pooled", (4, c2.shape[0], hp, wp))
        _pool_phases(c2, pooled)
        feat = self._buffer("features", (4, hp - 2, wp - 2, self.w3.shape[0]))
        for ph in range(4):
            _conv3x3_relu_last(pooled[ph], self.w3, self.b3, feat[ph])
        return feat

    def head(self, feat: np.ndarray, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """Probabilities of the windows with corners ``(rows, cols)`` from :meth:`features`."""
        n = len(rows)
        out = np.empty(n, np.float64)
        phase = ((rows % 2) * 2 + cols % 2).astype(np.int64)
        prow, pcol = (rows // 2).astype(np.int64), (cols // 2).astype(np.int64)
        buf = self._buffer("gathered", (min(n, GEMM_BATCH), self.fc1_t.shape[0]))
        c = feat.shape[3]
        flat = feat.reshape(feat.shape[0], feat.shape[1], -1)
        for a in range(0, n, GEMM_BATCH):
            sl = slice(a, min(n, a + GEMM_BATCH))
            x = buf[: sl.stop - sl.start]
            _gather(flat, c, phase[sl], prow[sl], pcol[sl], x)
            hid = x @ self.fc1_t
            hid += self.fc1_b
            np.maximum(hid, 0.0, out=hid)
            z = hid.astype(np.float64) @ self.head_w + self.head_b
            out[sl] = 1.0 / (1.0 + np.exp(-z))
        return out

    def rotated(self, image: np.ndarray, rows: np.ndarray, cols: np.ndarray, r: int) -> np.ndarray:
        """``P[n]``: the network on ``rot90(image[rows[n]:+60, cols[n]:+60], r)`` (one thread)."""
        rows = np.asarray(rows, np.int64)
        cols = np.asarray(cols, np.int64)
        if len(rows) == 0:
            return np.empty(0, np.float64)
        rr, cc = rotated_corners(rows, cols, image.shape, r)
        return self.head(self.features(np.rot90(image, r)), rr, cc)  # rot90: a view, copied once

    def windows(self, image: np.ndarray, rows: np.ndarray, cols: np.ndarray,
                rotations=(0,)) -> np.ndarray:
        """``P[q, n]`` of :meth:`rotated` for each ``rotations[q]``, one after the other."""
        return np.stack([self.rotated(image, rows, cols, r) for r in rotations]) if len(rotations) else \
            np.empty((0, len(rows)))
