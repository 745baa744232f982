"""Graph searches on a fixed-degree graph with two integer costs (numba-compiled).

A graph here is three ``(N, D)`` int64 arrays: ``succ[n, d]`` is the ``d``-th
successor of node ``n`` (``-1``: no edge), ``c1[n, d]`` and ``c2[n, d]`` the
edge's two non-negative costs (for planning: length and ``-log`` probability,
both as integer ticks, see :mod:`travlib.plan._graph`). Integer costs make
sums exact, so equal paths tie exactly, whatever the order of the additions.

Searches
--------
:func:`dijkstra_lex`
    Single-source (or multi-source) Dijkstra minimising ``(c1, c2)``
    lexicographically: distances and parents of every node, optionally stopping
    at the first target reached.
:func:`boa_star`
    The bi-objective A* of Hernandez, Yeoh, Baier, Zhang, Suazo, Koenig
    (BOA*, 2020; journal version 2023): the complete Pareto front of
    ``(c1, c2)`` from one start to a set of targets, one path per
    non-dominated cost pair, in order of increasing ``c1``. Its heuristics are
    exact single-objective distances to the targets (:func:`dijkstra_lex` on
    the reversed graph), which are consistent.

Priority queues are binary heaps of ``(key1, key2, value, node)`` int64 rows ordered
lexicographically by the two keys; Dijkstra uses lazy deletion.
"""

from __future__ import annotations

import numba
import numpy as np

#: "Infinite" distance: larger than any path's cost, and safe to add two of.
INF = np.int64(2**62)


# ------------------------------------------------------------------ heap helpers
@numba.njit(inline="always", cache=True)
def _less(a1, a2, b1, b2):
    return a1 < b1 or (a1 == b1 and a2 < b2)


@numba.njit(inline="always", cache=True)
def _hpush(hp, size, f1, f2, lab, nd):
    """Push an entry ``(f1, f2, label, node)`` on the binary heap ``hp[:size]``."""
    i = size
    while i > 0:
        p = (i - 1) >> 1
        if _less(f1, f2, hp[p, 0], hp[p, 1]):
            hp[i, :] = hp[p, :]
            i = p
        else:
            break
    hp[i, 0] = f1
    hp[i, 1] = f2
    hp[i, 2] = lab
    hp[i, 3] = nd
    return size + 1


@numba.njit(inline="always", cache=True)
def _hpop(hp, size):
    """Pop the smallest entry; returns ``(f1, f2, label, node, new size)``."""
    r1, r2, rl, rn = hp[0, 0], hp[0, 1], hp[0, 2], hp[0, 3]
    size -= 1
    x1, x2, xl, xn = hp[size, 0], hp[size, 1], hp[size, 2], hp[size, 3]
    i = 0
    while True:
        c = 2 * i + 1
        if c >= size:
            break
        if c + 1 < size and _less(hp[c + 1, 0], hp[c + 1, 1], hp[c, 0], hp[c, 1]):
            c += 1
        if _less(hp[c, 0], hp[c, 1], x1, x2):
            hp[i, :] = hp[c, :]
            i = c
        else:
            break
    if size > 0:
        hp[i, 0] = x1
        hp[i, 1] = x2
        hp[i, 2] = xl
        hp[i, 3] = xn
    return r1, r2, rl, rn, size


@numba.njit(cache=True)
def _grow(a, n):
    out = np.empty(n, dtype=a.dtype)
    out[:a.shape[0]] = a
    return out


# ---------------------------------------------------------------------- Dijkstra
@numba.njit(cache=True, nogil=True)
def dijkstra_lex(succ, c1, c2, sources, is_target, stop_at_target):
    """Dijkstra minimising ``(c1, c2)`` lexicographically from ``sources``.

    Parameters
    ----------
    succ, c1, c2 : (N, D) int64
        The graph (``succ = -1``: no edge).
    sources : (S,) int64
        Start nodes, all at distance ``(0, 0)``.
    is_target : (N,) bool
        Target nodes (used only when ``stop_at_target``).
    stop_at_target : bool
        Stop when the first target is settled (its distance is then final).

    Returns
    -------
    d1, d2 : (N,) int64
        Lexicographically smallest ``(c1, c2)`` from the sources (``INF``: not reached,
        or not settled before the stop).
    parent : (N,) int64
        Predecessor on that path (``-1`` at a source or an unreached node).
    reached : int64
        The target settled first (``-1``: none, or ``stop_at_target`` false).
    """
    n_nodes, deg = succ.shape
    d1 = np.full(n_nodes, INF, dtype=np.int64)
    d2 = np.full(n_nodes, INF, dtype=np.int64)
    parent = np.full(n_nodes, -1, dtype=np.int64)
    done = np.zeros(n_nodes, dtype=np.bool_)
    hp = np.empty((n_nodes * deg + sources.shape[0] + 1, 4), dtype=np.int64)  # a row per push
    size = 0
    for s in sources:
        if d1[s] != 0 or d2[s] != 0:
            d1[s] = 0
            d2[s] = 0
            size = _hpush(hp, size, 0, 0, s, 0)
    reached = -1
    while size > 0:
        g1, g2, u, _, size = _hpop(hp, size)
        if done[u] or g1 != d1[u] or g2 != d2[u]:
            continue
        done[u] = True
        if stop_at_target and is_target[u]:
            reached = u
            break
        for j in range(deg):
            v = succ[u, j]
            if v < 0 or done[v]:
                continue
            n1 = g1 + c1[u, j]
            n2 = g2 + c2[u, j]
            if _less(n1, n2, d1[v], d2[v]):
                d1[v] = n1
                d2[v] = n2
                parent[v] = u
                size = _hpush(hp, size, n1, n2, v, 0)
    if stop_at_target and reached < 0:
        return d1, d2, parent, np.int64(-1)
    if stop_at_target:
        for i in range(n_nodes):      # only settled distances are final
            if not done[i]:
                d1[i] = INF
                d2[i] = INF
    return d1, d2, parent, np.int64(reached)


# -------------------------------------------------------------------------- BOA*
#: Entries per chunk of a bucket of the Pareto search's open list.
_CHUNK = 64


@numba.njit(cache=True)
def _grow_rows(a, n):
    out = np.empty((n,) + a.shape[1:], dtype=a.dtype)
    out[:a.shape[0]] = a
    return out


@numba.njit(cache=True, nogil=True)
def boa_star(succ, c1, c2, h1, h2, start, is_target, max_labels, bucket_width, bound2, twin):
    """Complete Pareto front of ``(c1, c2)`` from ``start`` to the target set (BOA*).

    Parameters
    ----------
    succ, c1, c2 : (N, D) int64
        The graph.
    h1, h2 : (N,) int64
        Consistent lower bounds of each cost to the nearest target (``INF``: no
        target reachable), e.g. exact single-objective distances.
    start : int
    is_target : (N,) bool
        Target nodes; a path ends at the first target it reaches (a target is not expanded).
    max_labels : int
        Give up (``status = 1``) after generating this many labels (at most 2**31 - 1).
    bucket_width : int
        Width of the ``f1`` buckets of the open list (any positive value gives the
        same answer; it only changes the speed).
    bound2 : int
        Labels with ``f2 >= bound2`` are pruned from the start: ``INF``, or one more
        than the ``c2`` of the shortest path (the first solution BOA* finds, which
        dominates every label beyond it), known from the single-objective search.
    twin : (N,) int64
        ``twin[s] = d`` (or ``-1``) says that a path at ``d`` dominates a path of the same costs at
        ``s``: ``d`` has the same successors as ``s`` at the same ``c1`` and no larger ``c2``, so
        ``h1[d] = h1[s]`` and a label of ``s`` no better than one expanded at ``d`` is pruned too
        (a pose's driving node for its at-rest node, :mod:`travlib.plan._graph`).

    Returns
    -------
    sol : (M,) int64
        Label of each Pareto-optimal path, by increasing ``c1`` (and decreasing ``c2``).
    node, parent : (L,) int32
        Node and parent label of every generated label (follow ``parent`` to -1).
    status : int
        0 complete, 1 stopped at ``max_labels``.
    expanded : int
        Labels expanded.

    Notes
    -----
    ``g2_min[s]`` is the smallest ``c2`` of a label of ``s`` expanded so far;
    labels are expanded by lexicographic ``(f1, f2)``, ``f = g + h``, so a label
    whose ``g2 >= g2_min[s]`` (or whose ``f2`` is not below the best solution's
    ``c2``) is dominated and pruned. Ties (``>=``) keep one path per cost pair.

    The open list is a bucket queue on ``f1`` (``f1`` never decreases, the
    heuristic being consistent): entries ``(f1, f2, label, node)`` wait in
    buckets of width ``bucket_width`` made of chunks of :data:`_CHUNK` entries
    (so that pouring a bucket reads memory in order), and only the current
    bucket is a binary heap on ``(f1, f2)``, small enough to stay in cache.
    """
    n_nodes, deg = succ.shape
    g2_min = np.full(n_nodes, INF, dtype=np.int64)
    best2 = bound2                               # g2_min of the (virtual) goal
    node = np.empty(1024, dtype=np.int32)
    parent = np.empty(1024, dtype=np.int32)
    head = np.full(1024, -1, dtype=np.int64)     # first chunk of each bucket
    chunks = np.empty((64, _CHUNK, 4), dtype=np.int64)
    chunk_next = np.empty(64, dtype=np.int64)
    chunk_fill = np.zeros(64, dtype=np.int64)
    n_chunks = 0
    free = -1                                    # free list of chunks
    hp = np.empty((1024, 4), dtype=np.int64)     # heap of the current bucket
    sol = np.empty(64, dtype=np.int64)
    n_sol = 0
    size = 0
    expanded = 0
    status = 0
    if h1[start] >= INF or h2[start] >= INF or h2[start] >= bound2:
        return sol[:0], node[:0], parent[:0], status, expanded
    max_labels = min(max_labels, 2**31 - 1)
    f0 = h1[start]
    node[0] = start
    parent[0] = -1
    n_lab = 1
    size = _hpush(hp, size, h1[start], h2[start], 0, start)
    cur = 0                                      # current bucket
    waiting = 0                                  # entries in buckets after ``cur``
    while True:
        if size == 0:
            if waiting == 0:
                break
            cur += 1
            while head[cur] < 0:
                cur += 1
            ch = head[cur]
            head[cur] = -1
            while ch >= 0:
                fill = chunk_fill[ch]
                if size + fill > hp.shape[0]:
                    hp = _grow_rows(hp, 2 * (size + fill))
                for e in range(fill):
                    size = _hpush(hp, size, chunks[ch, e, 0], chunks[ch, e, 1], chunks[ch, e, 2],
                                  chunks[ch, e, 3])
                waiting -= fill
                nxt = chunk_next[ch]
                chunk_next[ch] = free
                free = ch
                ch = nxt
            continue
        f1, f2, lab, s, size = _hpop(hp, size)
        gs2 = f2 - h2[s]
        if gs2 >= g2_min[s] or f2 >= best2:
            continue
        tw = twin[s]
        if tw >= 0 and gs2 >= g2_min[tw]:
            continue
        g2_min[s] = gs2
        if is_target[s]:
            if n_sol == sol.shape[0]:
                sol = _grow(sol, 2 * n_sol)
            sol[n_sol] = lab
            n_sol += 1
            best2 = gs2
            continue
        expanded += 1
        gs1 = f1 - h1[s]
        for j in range(deg):
            t = succ[s, j]
            if t < 0:
                continue
            n2 = gs2 + c2[s, j]
            ht2 = h2[t]
            if n2 >= g2_min[t] or ht2 >= INF or n2 + ht2 >= best2:
                continue
            tw = twin[t]
            if tw >= 0 and n2 >= g2_min[tw]:
                continue
            if n_lab >= max_labels:
                status = 1
                break
            if n_lab == node.shape[0]:
                new = min(2 * n_lab, max_labels)
                node = _grow(node, new)
                parent = _grow(parent, new)
            nf1 = gs1 + c1[s, j] + h1[t]
            nf2 = n2 + ht2
            node[n_lab] = t
            parent[n_lab] = lab
            b = (nf1 - f0) // bucket_width
            if b <= cur:
                if size == hp.shape[0]:
                    hp = _grow_rows(hp, 2 * size)
                size = _hpush(hp, size, nf1, nf2, n_lab, t)
            else:
                if b >= head.shape[0]:
                    grown = np.full(max(2 * head.shape[0], b + 1), -1, dtype=np.int64)
                    grown[:head.shape[0]] = head
                    head = grown
                ch = head[b]
                if ch < 0 or chunk_fill[ch] == _CHUNK:
                    if free >= 0:
                        fresh = free
                        free = chunk_next[free]
                    else:
                        if n_chunks == chunks.shape[0]:
                            chunks = _grow_rows(chunks, 2 * n_chunks)
                            chunk_next = _grow(chunk_next, 2 * n_chunks)
                            chunk_fill = _grow(chunk_fill, 2 * n_chunks)
                        fresh = n_chunks
                        n_chunks += 1
                    chunk_next[fresh] = ch
                    chunk_fill[fresh] = 0
                    head[b] = fresh
                    ch = fresh
                e = chunk_fill[ch]
                chunks[ch, e, 0] = nf1
                chunks[ch, e, 1] = nf2
                chunks[ch, e, 2] = n_lab
                chunks[ch, e, 3] = t
                chunk_fill[ch] = e + 1
                waiting += 1
            n_lab += 1
        if status:
            break
    return sol[:n_sol], node[:n_lab], parent[:n_lab], status, expanded


# ------------------------------------------------------------------- utilities
def reverse_graph(succ: np.ndarray, c1: np.ndarray, c2: np.ndarray):
    """The reversed graph ``(pred, r1, r2)``, ``(N, D')`` with ``D'`` the largest in-degree."""
    n, deg = succ.shape
    src = np.repeat(np.arange(n, dtype=np.int64), deg)
    dst = succ.ravel()
    keep = dst >= 0
    src, dst, a, b = src[keep], dst[keep], c1.ravel()[keep], c2.ravel()[keep]
    order = np.argsort(dst, kind="stable")
    src, dst, a, b = src[order], dst[order], a[order], b[order]
    counts = np.bincount(dst, minlength=n)
    width = max(1, int(counts.max()) if len(counts) else 1)
    slot = np.arange(len(dst)) - np.repeat(np.cumsum(counts) - counts, counts)
    pred = np.full((n, width), -1, dtype=np.int64)
    r1 = np.zeros((n, width), dtype=np.int64)
    r2 = np.zeros((n, width), dtype=np.int64)
    pred[dst, slot] = src
    r1[dst, slot] = a
    r2[dst, slot] = b
    return pred, r1, r2


def label_path(lab: int, node: np.ndarray, parent: np.ndarray) -> np.ndarray:
    """Nodes of the path ending at label ``lab`` (start first)."""
    out = []
    while lab >= 0:
        out.append(int(node[lab]))
        lab = int(parent[lab])
    return np.asarray(out[::-1], dtype=np.int64)


def parent_path(end: int, parent: np.ndarray) -> np.ndarray:
    """Nodes from the root of a parent tree to ``end`` (root first)."""
    out = []
    while end >= 0:
        out.append(int(end))
        end = int(parent[end])
    return np.asarray(out[::-1], dtype=np.int64)
