"""Benchmark: the twin's verdict against the physics, on seeds nobody tuned on (issue 10).

Runs (or resumes) one campaign of ``--n`` executions per seed, every arm of the ablation
on the same poses and disturbances, into one SQLite store, then pools them and prints:

* per seed and arm: placed (ground truth), accepted by the twin, false rejects (share of
  placed), false accepts;
* pooled per arm: placed with its Wilson 95 % interval, and for every verdict (``twin``:
  the twin's own, the extraction probe then the localization after the release;
  ``probe``: the probe verdict alone; ``paper``: section 6.2 as written;
  ``floor``: the replay threshold with a 35 N floor, the twin's verdict before this
  issue) its accept rate, false rejects and false accepts with the one-sided 95 %
  Clopper-Pearson upper bound;
* paired comparisons of the arms (placed, exact McNemar p) and placed by tilt;

Arms run earlier into the same store for the same seeds, profile and ``--n`` (another
``--arms``) are pooled too, so the ablation can be run in parts;
* the peak force of the coupling over position control (paired median).

    python benchmarks/verdict.py [--seeds 201,202,203,204,205] [--n 100]
        [--arms adaptive,position,coupling,adaptive_paper] [--profile paper]
        [--db verdict.db] [--skill skill.json] [--workers 2] [--json out.json]

The default seeds are ``REPORTING_SEEDS`` (timbertwin.experiments.campaign); passing a
tuning seed prints a warning: numbers from it are not to be reported. The store is kept
(``--db``), so an interrupted run resumes, and a verdict can be judged again later.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

VERDICTS = ("twin", "probe", "paper", "floor")


def _pct(k: float, n: float) -> str:
    return f"{100.0 * k / n:5.1f} %" if n else "   - "


def _row_seed(seed: int, arm: str, a: dict[str, Any]) -> str:
    c = a["confusion"]
    placed = a["placed"]
    return (
        f"{seed:>5} {arm:<15} {a['placed']:>4}/{a['n']:<4} {a['accepted']:>5}  "
        f"{c['false_reject']:>4} ({_pct(c['false_reject'], placed)})  {c['false_accept']:>3}"
    )


class _Keyed:
    """A stored execution whose index is unique over the pooled seeds (pairs by seed and
    index, as the arms are paired within one seed)."""

    def __init__(self, e: Any, seed: int) -> None:
        self._e = e
        self.index = seed * 100_000 + int(e.index)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._e, name)


def _pooled(db: str, profile: str, n: int, seeds: tuple[int, ...]) -> list[Any]:
    """Every arm of every campaign of these seeds in the store (earlier runs with other
    arms too: same seed, same poses and disturbances), one execution per seed, index and
    arm (the first stored)."""
    from timbertwin.store import open_store

    out: dict[tuple[int, int, str], Any] = {}
    with open_store(db) as store:
        for seed in seeds:
            prefix = f"verdict-{profile}-n{n}-seed{seed}-"
            for c in sorted(store.campaigns(), key=lambda c: c.id):
                if not c.name.startswith(prefix):
                    continue
                for e in store.executions(c.id):
                    out.setdefault((seed, int(e.index), e.arm), _Keyed(e, seed))
    return list(out.values())


def main() -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--seeds", default=None, help="comma-separated (default: reporting seeds)")
    ap.add_argument("--n", type=int, default=100)
    ap.add_argument("--arms", default="adaptive,position,coupling,adaptive_paper")
    ap.add_argument("--profile", default="paper")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--db", type=Path, default=Path("verdict.db"))
    ap.add_argument("--skill", type=Path, default=None, help="skill file (default: teach one)")
    ap.add_argument("--json", type=Path, default=None, help="write the pooled summary here")
    args = ap.parse_args()

    from timbertwin.experiments.campaign import (
        REPORTING_SEEDS,
        SEEN_REPORTING_SEEDS,
        TUNING_SEEDS,
    )
    from timbertwin.experiments.campaign_run import run_stored_campaign
    from timbertwin.experiments.summary import summarize
    from timbertwin.twin.skill import load_skill

    seeds = tuple(int(s) for s in args.seeds.split(",")) if args.seeds else tuple(REPORTING_SEEDS)
    tuned = sorted(set(seeds) & set(TUNING_SEEDS))
    if tuned:
        print(
            f"WARNING: seeds {tuned} are tuning seeds: do not report these numbers", file=sys.stderr
        )
    seen = sorted(set(seeds) & set(SEEN_REPORTING_SEEDS))
    if seen:
        print(
            f"WARNING: seeds {seen} were seen before the localization was added "
            "(SEEN_REPORTING_SEEDS): their numbers are for the record, not fresh",
            file=sys.stderr,
        )
    arms = tuple(a.strip() for a in args.arms.split(",") if a.strip())
    skill_path = args.skill
    if skill_path is None:
        from timbertwin.cli import main as cli

        tmp = Path(tempfile.mkdtemp(prefix="tt-bench-verdict-"))
        cli(["teach", "--out", str(tmp / "demo.npz"), "--seed", "0", "--json"])
        cli(["learn", str(tmp / "demo.npz"), "--out", str(tmp / "skill.json"), "--json"])
        skill_path = tmp / "skill.json"
    skill = load_skill(skill_path)
    db = f"sqlite:///{args.db}"
    per_seed: dict[int, dict[str, Any]] = {}
    t0 = time.perf_counter()
    names = []
    for seed in seeds:
        name = f"verdict-{args.profile}-n{args.n}-seed{seed}-{'+'.join(arms)}"
        names.append(name)
        s = run_stored_campaign(
            skill,
            db=db,
            name=name,
            n=args.n,
            profile=args.profile,
            seed=seed,
            workers=args.workers,
            arms=arms,
            progress=True,
        )
        per_seed[seed] = s
    wall = time.perf_counter() - t0
    pooled_ex = _pooled(db, args.profile, args.n, seeds)
    pooled = summarize(pooled_ex)
    arms = tuple(sorted({e.arm for e in pooled_ex}, key=lambda a: (a not in arms, a)))

    print(f"\nprofile {args.profile}, seeds {list(seeds)}, n = {args.n} per seed and arm")
    print(f"{'seed':>5} {'arm':<15} {'placed':>9} {'accpt':>5}  {'false rej (of placed)':>14}  FA")
    for seed, s in per_seed.items():
        for arm in arms:
            if arm in s["arms"]:
                print(_row_seed(seed, arm, s["arms"][arm]))
    print("\npooled, per arm and verdict:")
    print(
        f"{'arm':<15} {'placed':>10} {'95 % CI':>13}  {'verdict':<6} {'accepted':>9} "
        f"{'false rej':>10} {'false acc':>9} {'FA upper 95 %':>13}"
    )
    for arm in arms:
        a = pooled["arms"][arm]
        lo, hi = a["success_ci95"]
        for k, vname in enumerate(VERDICTS):
            v = a["verdicts"].get(vname)
            if v is None:
                continue
            head = (
                f"{arm:<15} {a['placed']:>4}/{a['n']:<5} {100 * lo:5.1f}–{100 * hi:5.1f} %"
                if k == 0
                else " " * 37
            )
            fr, up = v["false_reject_share_of_placed"], v["false_accepts_upper95"]
            print(
                f"{head}  {vname:<6} {_pct(v['accepted'], v['n']):>9} "
                f"{100 * fr:8.1f} % {v['false_accepts']:>9} {100 * up:11.2f} %"
            )
    print("\npaired (placed, same poses and disturbances):")
    for key, p in pooled["paired"].items():
        print(
            f"  {key:<28} both {p['both']:>4}, only first {p['only_a']:>3}, only second "
            f"{p['only_b']:>3}, neither {p['neither']:>3}; "
            f"exact McNemar p = {p['p_mcnemar_exact']:.3g}"
        )
    print("\nplaced by tilt of the joint from the vertical:")
    for arm, rows in pooled["by_tilt"].items():
        cells = ", ".join(
            (
                "level"
                if r["tilt_deg"][1] <= 1e-3
                else f"[{r['tilt_deg'][0]:.0f}, {r['tilt_deg'][1]:.0f})°"
            )
            + f" {r['placed']}/{r['n']}"
            for r in rows
        )
        print(f"  {arm:<15} {cells}")
    ratio = pooled.get("peak_force_ratio_adaptive_over_position")
    if ratio:
        print(
            f"\npeak force adaptive / position (paired median over {ratio['n_pairs']}): "
            f"{ratio['median']:.2f}"
        )
    print(f"false accepts, all arms: {pooled['false_accepts_total']}; wall {wall:.0f} s")
    if args.json is not None:
        out = {"seeds": list(seeds), "profile": args.profile, "n": args.n, "pooled": pooled}
        out["per_seed"] = {str(k): {"arms": v["arms"]} for k, v in per_seed.items()}
        args.json.write_text(json.dumps(out, indent=2, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
