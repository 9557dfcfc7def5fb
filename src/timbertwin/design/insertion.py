"""How each stud goes in: interlock at one crossing (the skill) or drop (layered only).

Studs are ranked outwards from the supports; at every crossing the earlier stud
receives. For each stud, in rank order, the crossings with studs already in place are
its joints: one of those within ``max_skew_rad`` of 90° may interlock (nearest 90°
first), the others are layered half-laps; with none interlocking it drops straight
down. The first choice whose path sweeps clear of its receiving studs wins; if none
does the design is refused, naming the stud and what each choice hit.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from timbertwin.design.collision import PreparedSolid, poses_as_matrices, prepare, swept_collision
from timbertwin.design.geometry import ConvexPiece
from timbertwin.design.joint import CrossLapJoint
from timbertwin.design.options import PlanOptions
from timbertwin.design.paths import drop_path, skill_path, skip_own_neck
from timbertwin.design.placement import (
    JointKind,
    JointPlacement,
    local_joint,
    place_joint,
    skew_rad,
)
from timbertwin.design.reciprocal import ReciprocalStructure
from timbertwin.design.stud_geometry import NotchMemo, StudGeometry, stud_geometry
from timbertwin.errors import DesignError
from timbertwin.spatial import FloatArray, Pose


def rank_studs(structure: ReciprocalStructure) -> list[int]:
    """Stud indices breadth first from the supports over the crossings (ties by index)."""
    n = len(structure.studs)
    adj: dict[int, set[int]] = {i: set() for i in range(n)}
    for c in structure.crossings:
        a, b = c.studs
        adj[a].add(b)
        adj[b].add(a)
    depth = {i: 0 for i, s in enumerate(structure.studs) if max(s.on_support) >= 0}
    frontier = sorted(depth)
    while frontier:
        nxt = []
        for i in frontier:
            for j in sorted(adj[i]):
                if j not in depth:
                    depth[j] = depth[i] + 1
                    nxt.append(j)
        frontier = nxt
    missing = [structure.studs[i].name for i in range(n) if i not in depth]
    if missing:
        raise DesignError(f"studs {missing} are connected neither to a support nor to a stud")
    return sorted(range(n), key=lambda i: (depth[i], i))


@dataclass(eq=False)
class StudSolids:
    """The notched studs for the joints decided so far, memoised.

    ``decided`` (crossing index -> placement) grows as studs are placed; a stud's
    geometry depends on the placements on it, so it is cached per stud and set of
    placements, and its prepared (eroded) collision solid per geometry. ``obstacles``
    (truss frame: the support blocks) are what no insertion path may hit either.
    """

    structure: ReciprocalStructure
    joint: CrossLapJoint
    opt: PlanOptions
    decided: dict[int, JointPlacement] = field(default_factory=dict)
    obstacles: PreparedSolid | None = None

    def __post_init__(self) -> None:
        self.loc = local_joint(self.joint)
        self.local_pieces = (self.loc.receiving_pieces(), self.loc.inserted_pieces())
        self.on_stud: dict[int, list[int]] = {i: [] for i in range(len(self.structure.studs))}
        for cr in self.structure.crossings:
            for s in cr.studs:
                self.on_stud[s].append(cr.index)
        self._geoms: dict[tuple[int, frozenset[tuple[int, str, int]]], StudGeometry] = {}
        self._prepared: dict[int, PreparedSolid] = {}
        self._memo: dict[tuple[str, int, float], float] = {}
        self._notches: NotchMemo = {}
        self._placements: dict[tuple[int, int, str], JointPlacement] = {}
        self._pieces: dict[int, tuple[ConvexPiece, FloatArray]] = {}

    def placement(self, crossing: int, receiving: int, kind: JointKind) -> JointPlacement:
        """:func:`~timbertwin.design.placement.place_joint` of a crossing, memoised."""
        key = (crossing, receiving, kind)
        if key not in self._placements:
            cr = self.structure.crossings[crossing]
            self._placements[key] = place_joint(self.structure, cr, receiving, kind)
        return self._placements[key]

    def geometry(self, i: int, extra: dict[int, JointPlacement] | None = None) -> StudGeometry:
        """Stud ``i`` notched by the decided placements on it, ``extra`` overriding them."""
        pl = [self.decided[c] for c in self.on_stud[i] if c in self.decided]
        if extra:
            pl = [p for p in pl if p.crossing not in extra] + [
                p for k, p in extra.items() if k in self.on_stud[i]
            ]
        key = (i, frozenset((p.crossing, p.kind, p.receiving) for p in pl))
        if key not in self._geoms:
            self._geoms[key] = stud_geometry(
                self.structure,
                i,
                pl,
                self.joint,
                layered_clearance_m=self.opt.layered_clearance_m,
                local_pieces=self.local_pieces,
                local=self.loc,
                notch_memo=self._notches,
            )
        return self._geoms[key]

    def prepared(self, g: StudGeometry) -> PreparedSolid:
        """The eroded collision solid of a geometry (``opt.tolerance_m``)."""
        if id(g) not in self._prepared:
            self._prepared[id(g)] = prepare(
                g.collision_pieces,
                g.collision_tags,
                self.opt.tolerance_m,
                self._memo,
                piece_memo=self._pieces,
            )
        return self._prepared[id(g)]


@dataclass(frozen=True, eq=False)
class Insertion:
    """How one stud goes in: ``mode``, its interlocking joint, its path (K, 4, 4)."""

    mode: str
    primary: JointPlacement | None
    path: FloatArray


@dataclass(frozen=True, eq=False)
class Insertions:
    """Every stud's insertion (by stud index) and the number of pair sweeps made."""

    by_stud: dict[int, Insertion]
    pair_sweeps: int


def _earlier_crossings(solids: StudSolids, s: int, rank: dict[int, int]) -> list[int]:
    """Crossings of stud ``s`` with studs ranked before it (its joints, as inserted)."""
    crossings = solids.structure.crossings
    return [
        c
        for c in solids.on_stud[s]
        if rank[next(x for x in crossings[c].studs if x != s)] < rank[s]
    ]


def _trial(
    solids: StudSolids, s: int, earlier: list[int], prim: int | None
) -> dict[int, JointPlacement]:
    """The placements if stud ``s`` interlocks at crossing ``prim`` (None: drops)."""
    trial: dict[int, JointPlacement] = {}
    for c in earlier:
        recv = next(x for x in solids.structure.crossings[c].studs if x != s)
        kind: JointKind = "interlocking" if c == prim else "layered"
        trial[c] = solids.placement(c, recv, kind)
    return trial


def _first_hit(
    solids: StudSolids,
    s: int,
    trial: dict[int, JointPlacement],
    prim: int | None,
    path: FloatArray,
    earlier: list[int],
) -> tuple[str, int]:
    """What the stud's path first hits among its receiving studs and the obstacles (""
    if nothing), and the number of stud-pair sweeps made."""
    studs = solids.structure.studs
    moving = solids.prepared(solids.geometry(s, trial))
    n = 0
    for c in earlier:
        recv = trial[c].receiving
        static = solids.prepared(solids.geometry(recv, trial))
        skip = skip_own_neck(trial[prim] if prim is not None else None)
        hit = swept_collision(moving, path, static, studs[recv].T_truss_stud, skip)
        n += 1
        if hit is not None:
            how = f"interlocking at J{prim:02d}" if prim is not None else "dropping"
            return (
                f"{how}: {hit.tag_moving} hits {studs[recv].name} ({hit.tag_static}) at "
                f"sample {hit.sample}"
            ), n
    if solids.obstacles is not None:
        hit = swept_collision(moving, path, solids.obstacles, Pose())
        if hit is not None:
            how = f"interlocking at J{prim:02d}" if prim is not None else "dropping"
            return f"{how}: {hit.tag_moving} hits the {hit.tag_static} at sample {hit.sample}", n
    return "", n


def _choose(
    solids: StudSolids, s: int, rank: dict[int, int], local_path: FloatArray
) -> tuple[Insertion, int]:
    """Stud ``s``'s insertion (its placements added to ``solids.decided``) and sweeps."""
    structure, opt = solids.structure, solids.opt
    earlier = _earlier_crossings(solids, s, rank)
    cands = sorted(
        (c for c in earlier if skew_rad(structure.crossings[c].angle_rad) <= opt.max_skew_rad),
        key=lambda c: skew_rad(structure.crossings[c].angle_rad),
    )
    tried: list[str] = []
    sweeps = 0
    trial: dict[int, JointPlacement] = {}
    for prim in [*cands, None]:
        trial = _trial(solids, s, earlier, prim)
        if prim is None:
            T = structure.studs[s].T_truss_stud
            path = drop_path(T, opt.drop_height_m, opt.drop_samples)
        else:
            path = skill_path(structure, solids.loc, trial[prim], local_path)
        hit_msg, n = _first_hit(solids, s, trial, prim, path, earlier)
        sweeps += n
        if not hit_msg:
            solids.decided.update(trial)
            primary = trial[prim] if prim is not None else None
            mode = "place" if prim is None else "insert_skill"
            return Insertion(mode, primary, path), sweeps
        tried.append(hit_msg)
    into = [structure.studs[trial[c].receiving].name for c in earlier]
    raise DesignError(
        f"stud {structure.studs[s].name} cannot be inserted into {into} without collision: "
        + "; ".join(tried)
    )


def choose_insertions(solids: StudSolids, order_rank: list[int]) -> Insertions:
    """Every stud's insertion, in rank order (``solids.decided`` holds every joint after).

    Raises:
        DesignError: a stud cannot be inserted without collision (names it, and what
            each way of inserting it hit).
    """
    rank = {s: k for k, s in enumerate(order_rank)}
    local_path = poses_as_matrices(solids.loc.insertion_path(solids.opt.path_samples).poses)
    by_stud: dict[int, Insertion] = {}
    sweeps = 0
    for s in order_rank:
        by_stud[s], n = _choose(solids, s, rank, local_path)
        sweeps += n
    return Insertions(by_stud, sweeps)
