"""Rate psi's last layers only at the output cells that can be candidates.

psi is fully convolutional, so one pass over a rotated image rates every output cell, but in a
full bin only about 15 % of them can be candidates (raised, over the bin floor, fingertips inside),
scattered over the image.  Tiling the output does not pay (the receptive field around each tile
costs more than the empty cells it skips), but the network's cost sits in its last layers (most
channels), which can be computed cell by cell: the network is split into a *trunk* (every hidden
layer but the last :data:`SPARSE_HIDDEN_LAYERS`), run densely on each rotation's candidate box as
before, and a *head* (those last hidden layers and the 1 x 1 output), run only where needed.  Each
head layer gathers, for every cell it must compute, the k x k input rows its kernel reads, and
multiplies them with the kernel as one matrix; working back from the candidate cells, a layer must
compute the cells that the next layer's kernels read.  The outputs equal those of the dense pass
up to float rounding.  This module holds the cell bookkeeping (core dependencies only: NumPy,
OpenCV, numba); the split network is
:class:`binpick.model.network.SplitGraspNetwork`, run by either backend.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass

import cv2
import numpy as np

from ..jit import kernel
from .architecture import NetworkConfig

__all__ = [
    "SPARSE_HIDDEN_LAYERS",
    "SPLIT_BELOW",
    "HeadLayer",
    "head_layers",
    "gather_indices",
    "candidate_boxes",
    "rate_candidates",
]

SPARSE_HIDDEN_LAYERS = 2
"""Hidden layers in the head of a newly exported split network (a split file says its own); chosen
by timing 1, 2 and 3 (docs/performance.md, "Constants chosen by timing")."""


SPLIT_BELOW = 0.4
"""The split network rates the boxes when fewer than this fraction of their cells are wanted, else
the whole network does: the split's cost grows with the wanted cells, the whole network's does not
(where the two cross: docs/performance.md, "Constants chosen by timing")."""


@dataclass(frozen=True)
class HeadLayer:
    """A head convolution's geometry: kernel side and dilation (stride 1)."""

    kernel: int
    dilation: int = 1

    @property
    def reach(self) -> int:
        """How many more input cells than output cells a side has."""
        return (self.kernel - 1) * self.dilation


def head_layers(network: NetworkConfig, hidden: int | None = None) -> tuple[HeadLayer, ...] | None:
    """The head of ``network``: its last ``hidden`` hidden layers (default
    :data:`SPARSE_HIDDEN_LAYERS`) and the 1 x 1 output; None where it cannot be split (too few
    layers, or a stride among the head's)."""
    hidden = SPARSE_HIDDEN_LAYERS if hidden is None else hidden
    if not 0 < hidden < len(network.layers) or any(layer.stride != 1 for layer in network.layers[-hidden:]):
        return None
    return tuple(HeadLayer(layer.kernel, layer.dilation) for layer in network.layers[-hidden:]) + (HeadLayer(1),)


def _read_by(cells: np.ndarray, layer: HeadLayer) -> np.ndarray:
    """(h + reach, w + reach) bool: the input cells that ``layer``'s kernels read for ``cells`` (h, w) bool."""
    rows, cols = cells.shape
    grown = np.zeros((rows + layer.reach, cols + layer.reach), dtype=np.uint8)
    grown[:rows, :cols] = cells
    # Input cell (y, x) is read when any output cell (y - di d, x - dj d) is wanted: a dilation by
    # the kernel's taps (a symmetric set about the anchor at the far corner).
    taps = np.zeros((layer.reach + 1, layer.reach + 1), dtype=np.uint8)
    taps[:: layer.dilation, :: layer.dilation] = 1
    return cv2.dilate(grown, taps, anchor=(layer.reach, layer.reach), borderType=cv2.BORDER_CONSTANT, borderValue=0) > 0


def _gather_layer_py(computed, position, kernel, dilation, indices, computed_position):
    """Fill ``indices`` (n k^2,) int64 with ``position`` (the row of each input cell among the
    cells the previous layer computed) at every tap of every computed cell, in the order (cell,
    kernel row, kernel column), and ``computed_position`` (h, w) int64 with each computed cell's
    row among them (-1 elsewhere)."""
    rows, cols = computed.shape
    count = 0
    for i in range(rows):
        for j in range(cols):
            computed_position[i, j] = -1
            if computed[i, j]:
                computed_position[i, j] = count
                base = count * kernel * kernel
                for di in range(kernel):
                    for dj in range(kernel):
                        indices[base + di * kernel + dj] = position[i + di * dilation, j + dj * dilation]
                count += 1


def _gather_layer_numpy(computed, position, kernel, dilation, indices, computed_position):
    """:func:`_gather_layer_py` vectorised (integers: the same values)."""
    i, j = np.nonzero(computed)  # row-major, as the loops count
    computed_position[:] = -1
    computed_position[i, j] = np.arange(len(i))
    taps = np.arange(kernel) * dilation
    rows = i[:, None, None] + taps[None, :, None]
    cols = j[:, None, None] + taps[None, None, :]
    indices[: len(i) * kernel * kernel] = position[rows, cols].reshape(-1)


_gather_layer = kernel(_gather_layer_py, _gather_layer_numpy, cache=True, nogil=True, boundscheck=False)


def gather_indices(wanted: np.ndarray, layers: tuple[HeadLayer, ...]) -> list[np.ndarray]:
    """The rows each head layer gathers to compute the output cells ``wanted`` (h, w) bool of one box.

    Returns one (n_l k_l^2,) int64 array per layer, in the order (cell, kernel row, kernel column):
    the first indexes the trunk's output flattened row-major (its shape is ``wanted``'s grown by
    every layer's ``reach``), each later one the cells the previous layer computed, in row-major
    order.  The last layer computes exactly the cells of ``wanted``, in row-major order.
    """
    needed = [np.ascontiguousarray(wanted, dtype=bool)]
    for layer in reversed(layers):
        needed.insert(0, _read_by(needed[0], layer))
    position = np.arange(needed[0].size, dtype=np.int64).reshape(needed[0].shape)  # the trunk: every cell
    indices = []
    for layer, computed in zip(layers, needed[1:]):
        gathered = np.empty(int(computed.sum()) * layer.kernel**2, dtype=np.int64)
        computed_position = np.empty(computed.shape, dtype=np.int64)
        _gather_layer(computed, position, layer.kernel, layer.dilation, gathered, computed_position)
        indices.append(gathered)
        position = computed_position
    return indices


def candidate_boxes(cells: np.ndarray) -> Iterator[tuple[int, slice, slice]]:
    """(k, row slice, column slice) of the bounding box of each rotation's True cells in ``cells``
    (N, H', W') bool; rotations without one are left out."""
    for k, plane in enumerate(cells):
        rows, cols = np.nonzero(plane.any(axis=1))[0], np.nonzero(plane.any(axis=0))[0]
        if rows.size:
            yield k, slice(rows[0], rows[-1] + 1), slice(cols[0], cols[-1] + 1)


def _window(stack: np.ndarray, k: int, rows: slice, cols: slice, stride: int, window: int) -> np.ndarray:
    """(1, C, S_r, S_c) float32: rotation ``k``'s input pixels that give the output cells ``rows`` x ``cols``."""
    first_row, first_col = rows.start * stride, cols.start * stride
    crop = stack[k, first_row : (rows.stop - 1) * stride + window, first_col : (cols.stop - 1) * stride + window]
    return np.ascontiguousarray(np.moveaxis(crop, -1, 0))[None]


def rate_candidates(
    rate_window: Callable[[np.ndarray], np.ndarray],
    rate_cells: Callable[[np.ndarray, list[np.ndarray]], np.ndarray] | None,
    stack: np.ndarray,
    cells: np.ndarray,
    stride: int,
    window: int,
    layers: tuple[HeadLayer, ...] | None,
    channels: int,
    parallel_map: Callable | None = None,
) -> np.ndarray:
    """Network outputs at ``cells``, per rotation on the bounding box of its wanted cells.

    Parameters
    ----------
    rate_window
        The whole network: (1, C, S_r, S_c) float32 window -> (1, channels, H_r, W_r) float32.
    rate_cells
        The split network: (window, :func:`gather_indices`) -> (n, channels) float32 at the wanted
        cells in row-major order; used for every box when fewer than :data:`SPLIT_BELOW` of the
        boxes' cells are wanted.  None (or ``layers`` None): the whole network.
    stack
        (N, P, P, C) float32 rotated input images, channels last (:func:`binpick.window.rotate_stack`).
    cells
        (N, H', W') bool output cells wanted.
    stride, window
        The network's output stride and receptive field [px].
    layers
        Its head (:func:`head_layers`); ``channels`` its output channels.
    parallel_map
        ``map``-like (function, boxes) -> results, to rate the boxes concurrently (e.g.
        :meth:`binpick.model.backend.OnnxSplit.map`); None: one after another.

    Returns
    -------
    (N, channels, H', W') float32: the boxes' cells rated (all of a box the whole network rated,
    the wanted ones of a split box), 0 elsewhere.
    """
    outputs = np.zeros((cells.shape[0], channels) + cells.shape[1:], dtype=np.float32)
    boxes = list(candidate_boxes(cells))
    # One network for every box: alternating between the whole and the split network measured
    # slower than either alone (with intra-op threads, each one's threads spun after its run).
    box_cells = sum((rows.stop - rows.start) * (cols.stop - cols.start) for _, rows, cols in boxes)
    split = rate_cells is not None and layers is not None and cells.sum() < SPLIT_BELOW * box_cells

    def rated(box):
        k, rows, cols = box
        crop = _window(stack, k, rows, cols, stride, window)
        return rate_cells(crop, gather_indices(cells[k, rows, cols], layers)) if split else rate_window(crop)[0]

    for (k, rows, cols), values in zip(boxes, (parallel_map or map)(rated, boxes)):
        box = outputs[k, :, rows, cols]  # a view
        if split:
            box[:, cells[k, rows, cols]] = values.T
        else:
            box[...] = values
    return outputs
