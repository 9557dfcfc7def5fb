"""The precedence graph of the assembly and the order the studs go in.

With every notch known, each stud's insertion path is swept against every other stud
whose box it approaches: a stud whose path would hit another goes before it. With one
edge per crossing (R before I) these edges form the precedence graph; the order is a
topological sort of it (ties by rank), so every stud is inserted only into studs in
place and its path is clear of everything built before it.
"""

from __future__ import annotations

import heapq

import numpy as np

from timbertwin.design.collision import PreparedSolid, swept_collision
from timbertwin.design.placement import JointPlacement
from timbertwin.design.reciprocal import ReciprocalStructure
from timbertwin.errors import DesignError
from timbertwin.spatial import FloatArray


def _aabb(g: PreparedSolid, poses: FloatArray) -> FloatArray:
    pts = np.concatenate(g.vertices)
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    corners = np.array(
        [
            [pts[:, 0].min(), pts[:, 1].min(), pts[:, 2].min()],
            [pts[:, 0].max(), pts[:, 1].max(), pts[:, 2].max()],
        ]
    )
    box = np.array(
        [
            [corners[i, 0], corners[j, 1], corners[k, 2]]
            for i in (0, 1)
            for j in (0, 1)
            for k in (0, 1)
        ]
    )
    w = np.einsum("kij,nj->kni", poses[:, :3, :3], box) + poses[:, None, :3, 3]
    lo = np.minimum(lo, w.min(axis=(0, 1)))
    hi = np.maximum(hi, w.max(axis=(0, 1)))
    return np.stack([lo, hi])


def precedence_edges(
    structure: ReciprocalStructure,
    decided: dict[int, JointPlacement],
    paths: dict[int, FloatArray],
    prepared: list[PreparedSolid],
) -> tuple[list[tuple[int, int]], int]:
    """Precedence edges ``(before, after)`` by stud index and the number of sweeps made.

    One edge per joint (R before I), and ``(s, b)`` wherever stud ``s``'s insertion path
    would hit stud ``b`` in its final form (broad phase: their swept and final boxes in
    the truss frame).
    """
    studs = structure.studs
    n = len(studs)
    edges = {(jp.receiving, jp.inserted) for jp in decided.values()}
    partners = {(jp.receiving, jp.inserted): jp for jp in decided.values()}
    swept = np.array([_aabb(prepared[i], paths[i]) for i in range(n)]).reshape(n, 2, 3)
    final = np.array(
        [_aabb(prepared[i], studs[i].T_truss_stud.as_matrix()[None]) for i in range(n)]
    ).reshape(n, 2, 3)
    # broad phase, all pairs at once: (s, b) where s's swept box meets b's final box
    near = np.all(
        (swept[:, None, 0] <= final[None, :, 1]) & (swept[:, None, 1] >= final[None, :, 0]),
        axis=2,
    )
    checks = 0
    for s, b in zip(*np.nonzero(near), strict=True):
        s, b = int(s), int(b)
        if b == s or (s, b) in partners or (b, s) in partners:
            # (s, b): b is inserted into s later, never in s's way; (b, s): checked when
            # s was placed, against b with fewer notches (a superset of its final solid)
            continue
        hit = swept_collision(prepared[s], paths[s], prepared[b], studs[b].T_truss_stud)
        checks += 1
        if hit is not None:
            edges.add((s, b))
    return sorted(edges), checks


def topological_order(
    n: int, edges: list[tuple[int, int]], rank: dict[int, int], names: list[str]
) -> list[int]:
    """A topological order of the precedence graph, ties broken by ``rank``.

    Raises:
        DesignError: the graph has a cycle (names the studs on it).
    """
    indeg = [0] * n
    out: dict[int, list[int]] = {i: [] for i in range(n)}
    for a, b in edges:
        out[a].append(b)
        indeg[b] += 1
    heap = [(rank[i], i) for i in range(n) if indeg[i] == 0]
    heapq.heapify(heap)
    order: list[int] = []
    while heap:
        _, i = heapq.heappop(heap)
        order.append(i)
        for j in out[i]:
            indeg[j] -= 1
            if indeg[j] == 0:
                heapq.heappush(heap, (rank[j], j))
    if len(order) < n:
        stuck = [names[i] for i in range(n) if indeg[i] > 0]
        raise DesignError(
            f"the precedence graph has a cycle among studs {stuck}: each must go in before "
            "another of them (insertion paths block each other)"
        )
    return order
