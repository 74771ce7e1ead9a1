"""The k largest scores of every row, as a custom operator ``torch.ops.graspseg.topk_indices``.

Why not ``torch.topk``: DGCNN rebuilds its graph three times per forward, each a top-20 over a
2,048 x 2,048 score matrix, and on a two-core CPU ``torch.topk`` spent about a third of the whole
forward there (it copies every row into (value, index) pairs and partially sorts them).
This kernel never sorts a row. It takes the maximum of each 16-wide block of the row (a
vectorised pass), finds the k-th largest block maximum ``tau`` (every one of the k largest
scores is at least ``tau``, and lies in one of the k blocks whose maximum is at least ``tau``),
and selects among the scores of those k blocks only, a few dozen per row.
``bench/performance.py`` times the network with it; tests hold it equal to ``torch.topk``.

It is a registered operator, not a Python helper, so the scripted network that the service
loads calls it from inside its graph (``torch.jit.load`` and ``torch.export.load`` need this
module imported first: ``model.weights`` does it). The rows are split across the calling
thread's intra-op threads (``torch.get_num_threads``, which ``model.threads.SharedCores`` sets
per forward) on a small pool of plain threads; the kernel releases the GIL.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from functools import cache

import numpy as np
import torch
from numba import njit
from torch import Tensor

from model.compiled import disk_cache

_CACHE = disk_cache(__file__)

BLOCK = 16  # scores per block of the first pass
SMALL = 64  # up to this many candidates, place each by its rank (no selection step)
MIN_ROWS_PER_THREAD = 256  # fewer rows than this per thread are not worth a thread hand-off


@njit(cache=_CACHE, nogil=True, boundscheck=False, fastmath=True, inline="always")
def _block_max(row: np.ndarray, block_max: np.ndarray, blocks: int) -> None:
    """The maximum of each 16-wide block of ``row`` (fastmath lets it vectorise)."""
    for b in range(blocks):
        base = b * BLOCK
        top = row[base]
        for j in range(base + 1, base + BLOCK):
            top = max(top, row[j])
        block_max[b] = top


@njit(cache=_CACHE, nogil=True, boundscheck=False)
def _kth_largest(vals: np.ndarray, n: int, k: int) -> float:
    """The k-th largest of ``vals[:n]`` (1 <= k <= n), which it overwrites. While there are many,
    the least of k disjoint groups' maxima (k distinct values, so at most the k-th largest)
    drops every value below it; then the value with fewer than k above it and k or more at or
    above it is the answer."""
    while n > 2 * k:
        bound = np.float32(np.inf)
        for g in range(k):
            lo, hi = g * n // k, (g + 1) * n // k
            top = vals[lo]
            for q in range(lo + 1, hi):
                top = max(top, vals[q])
            bound = min(bound, top)
        kept = 0
        for q in range(n):
            if vals[q] >= bound:
                vals[kept] = vals[q]
                kept += 1
        if kept == n:  # ties: no progress, rank what is left
            break
        n = kept
    for a in range(n):
        greater, equal = 0, 0
        for b in range(n):
            greater += vals[b] > vals[a]
            equal += vals[b] == vals[a]
        if greater < k <= greater + equal:
            return vals[a]
    return vals[0]  # not reached for finite values


@njit(cache=_CACHE, nogil=True, boundscheck=False)
def _select_rows(scores: np.ndarray, k: int, out: np.ndarray, first: int, last: int) -> int:
    """Rows ``first:last`` of ``out`` (R, k) get the indices of their row's k largest scores,
    largest first, ties in index order. Returns how many rows came out with fewer than k
    candidates, which only NaN scores cause; the caller then recomputes with ``torch.topk``."""
    m = scores.shape[1]
    blocks = m // BLOCK
    block_max = np.empty(max(blocks, 1), scores.dtype)
    scratch = np.empty(m, scores.dtype)
    values = np.empty(m, scores.dtype)
    columns = np.empty(m, np.int64)
    picked = np.empty(k, scores.dtype)
    bad = 0
    for i in range(first, last):
        row = scores[i]
        _block_max(row, block_max, blocks)
        if blocks >= k:
            scratch[:blocks] = block_max[:blocks]
            tau = _kth_largest(scratch, blocks, k)
        else:
            tau = np.float32(-np.inf)
        c = 0
        for b in range(blocks):
            if block_max[b] >= tau:
                for j in range(b * BLOCK, (b + 1) * BLOCK):
                    if row[j] >= tau:
                        values[c] = row[j]
                        columns[c] = j
                        c += 1
        for j in range(blocks * BLOCK, m):  # the part-block at the end, if any
            if row[j] >= tau:
                values[c] = row[j]
                columns[c] = j
                c += 1
        if c < k:
            bad += 1
            continue
        o = out[i]
        if c <= SMALL:
            for a in range(c):  # rank among the candidates, ties by position (= by index)
                rank = 0
                for b in range(c):
                    rank += np.int64(values[b] > values[a]) + np.int64(values[b] == values[a]) * np.int64(b < a)
                if rank < k:
                    o[rank] = columns[a]
            continue
        scratch[:c] = values[:c]
        kth = _kth_largest(scratch, c, k)
        q = 0
        for a in range(c):
            if values[a] > kth:
                picked[q], o[q] = values[a], columns[a]
                q += 1
        for a in range(c):
            if q == k:
                break
            if values[a] == kth:
                picked[q], o[q] = values[a], columns[a]
                q += 1
        for a in range(1, k):  # largest first (insertion, stable: ties stay in index order)
            p, v, col = a, picked[a], o[a]
            while p > 0 and picked[p - 1] < v:
                picked[p], o[p] = picked[p - 1], o[p - 1]
                p -= 1
            picked[p], o[p] = v, col
    return bad


@cache
def _pool() -> ThreadPoolExecutor:
    return ThreadPoolExecutor(max_workers=max(1, (os.cpu_count() or 1) - 1), thread_name_prefix="graspseg-topk")


def select(scores: np.ndarray, k: int, threads: int = 1) -> np.ndarray:
    """(R, M) float32 or float64 C-contiguous scores -> (R, k) int64 indices of each row's k
    largest, largest first; rows split over ``threads`` threads."""
    rows = scores.shape[0]
    out = np.empty((rows, k), np.int64)
    parts = max(1, min(threads, rows // MIN_ROWS_PER_THREAD))
    bounds = [rows * p // parts for p in range(parts + 1)]
    futures = [_pool().submit(_select_rows, scores, k, out, bounds[p], bounds[p + 1]) for p in range(1, parts)]
    bad = _select_rows(scores, k, out, bounds[0], bounds[1]) + sum(f.result() for f in futures)
    if bad:
        out = torch.from_numpy(scores).topk(k, dim=-1).indices.numpy()
    return out


@torch.library.custom_op("graspseg::topk_indices", mutates_args=())
def topk_indices(scores: Tensor, k: int) -> Tensor:
    """(..., M) scores -> (..., k) int64 indices of the k largest along the last dimension,
    largest first: ``scores.topk(k).indices`` up to the order of tied scores."""
    if not 1 <= k <= scores.shape[-1]:
        raise ValueError(f"k = {k} neighbours asked of {scores.shape[-1]} points: k must be between 1 and the number of points")
    dtype = torch.float64 if scores.dtype == torch.float64 else torch.float32  # float64 stays exact (bench/performance.py)
    flat = scores.detach().reshape(-1, scores.shape[-1]).to(dtype).contiguous()
    picked = select(flat.numpy(), k, torch.get_num_threads())
    return torch.from_numpy(picked).view(*scores.shape[:-1], k)


@topk_indices.register_fake
def _(scores: Tensor, k: int) -> Tensor:
    return scores.new_empty((*scores.shape[:-1], k), dtype=torch.long)
