"""Benchmark: the whole default truss built in the simulated cell (issue 12).

For each seed and arm, :func:`~timbertwin.twin.sim.assembly_run.run_plan_assembly` runs
every step of the default design's plan (``timbertwin design``'s defaults) with the
skill taught and learned at seed 0, at the ``paper`` profile, going on past a failed
step (``--continue-on-failure``) so that every stud is counted. Arms:

* ``as_built``: each stud localized after it is placed, later steps aimed at the
  structure as built, collaboration mode on (the twin's default);
* ``as_built_alone``: the same without the human (no collaboration mode);
* ``nominal``: the ablation, steps aimed at the design, collaboration mode on;
* ``as_built_physics``, ``as_built_physics_alone``, ``nominal_physics``: the same
  three with the place steps in physics too (``--place-physics``:
  :mod:`timbertwin.twin.sim.place_step`; the default of ``timbertwin assemble``);
* not run unless named: ``as_built_physics_plan_studs``, the plan's own studs in the
  interlocking steps (``--plan-studs``), for a plan that grasps them over their
  crossing (``timbertwin design``'s default since 2026-12-22);
  ``as_built_physics_feed``, ``as_built_physics_feed_alone`` and
  ``nominal_physics_feed``, the physics arms with the interlocking steps' studs picked
  at the stock feed in physics (``--feed-pick``, experimental).

Prints per seed and arm: steps completed, studs placed by the simulation's account
(studs in physics: seated and locked after the release), false accepts,
the failed steps and why, wall time; then per arm: complete builds, median wall time,
and the as-built deviation from the design per stud source (median and max, measured
and true) in assembly order.

    python benchmarks/assembly.py [--seeds 11,12,...,20] [--arms as_built,as_built_alone,nominal]
        [--db assembly.db] [--skill skill.json] [--plan plan.json] [--json out.json]
    python benchmarks/assembly.py --table out1.json out2.json   # the table, runs merged

Seeds: ``TUNING_SEEDS`` (1-10) are the ones failures may be diagnosed on (1-3 from the
start, 4-10 added on 2026-12-22 for the structure's re-targeting); seeds 11-20
were reported on 2026-12-16 and their failures then diagnosed (the receiving stud
through the robot at step 14), seeds 21-30 reported on 2026-12-17 and their failures
(seeds 25, 26, step 18: the back-out's jam, the depth false reject) diagnosed, so they
are ``SEEN_SEEDS``, and so are seeds 31-40 (reported on 2026-12-17, seed 31's contact
then diagnosed), 41-43 (a run on 2026-12-22 stopped to add the physical re-grasp;
nothing was chosen on them), 51-55 (a run stopped when seed 54 showed the re-grasp's
transfer passing the base axis, then fixed), 61-70, 71-80 and 81-90 (reported on
2026-12-22, their failures' kind then worked on, on the tuning seeds only), 91-110
(reported on 2026-12-22; the hand's contacts in the ablation at seeds 93 and 106 then
worked on), 111-120 (the plan's own studs, reported) and 121-130 (reported on
2026-12-22, fourth session: the crossing grasp; nothing was chosen on them), 131-140
(reported on 2026-12-22, fifth session: the screws; seed 138's S14 then looked at),
141-150 (the feed pick, reported the same day; nothing chosen on them), 151-160
(reported on 2026-12-22, sixth session: the stud turned over its seat; seed 138, seen,
was where the cause was found); the default, ``REPORT_SEEDS`` (161-170), chose nothing.
The physics place steps and the physical re-grasp (2026-12-22) were built on the
tuning seeds. The script warns when asked to report on the others. Robot contacts:
the arm's (and the held stud's) contacts in the physics cells, and those the link model
finds in kinematic place steps, each a protective stop. Simulated time: the physics
cells' time;
RTF = simulated time / wall time. One core per build (the builds run one after the other).
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

ARMS = {
    "as_built": {"targets": "as_built", "collaboration": True},
    "as_built_alone": {"targets": "as_built", "collaboration": False},
    "nominal": {"targets": "nominal", "collaboration": True},
    # the place steps in physics too (twin.sim.place_step): the twin's default
    "as_built_physics": {"targets": "as_built", "collaboration": True, "place_physics": True},
    "as_built_physics_alone": {
        "targets": "as_built",
        "collaboration": False,
        "place_physics": True,
    },
    "nominal_physics": {"targets": "nominal", "collaboration": True, "place_physics": True},
    # the plan's own studs in the interlocking steps (experimental, --plan-studs)
    "as_built_physics_plan_studs": {
        "targets": "as_built",
        "collaboration": True,
        "place_physics": True,
        "plan_studs": True,
    },
    # the interlocking steps' studs picked at the stock feed in physics (experimental,
    # --feed-pick; twin.sim.regrasp.pick_at_feed)
    "as_built_physics_feed": {
        "targets": "as_built",
        "collaboration": True,
        "place_physics": True,
        "feed_pick": True,
    },
    "as_built_physics_feed_alone": {
        "targets": "as_built",
        "collaboration": False,
        "place_physics": True,
        "feed_pick": True,
    },
    "nominal_physics_feed": {
        "targets": "nominal",
        "collaboration": True,
        "place_physics": True,
        "feed_pick": True,
    },
}
#: arms run only when named
OPT_IN_ARMS = (
    "as_built_physics_plan_studs",
    "as_built_physics_feed",
    "as_built_physics_feed_alone",
    "nominal_physics_feed",
)
TUNING_SEEDS = tuple(range(1, 11))
SEEN_SEEDS = (*range(11, 44), *range(51, 56), *range(61, 161))
REPORT_SEEDS = tuple(range(161, 171))


def _files(tmp: Path, plan: Path | None, skill: Path | None) -> tuple[Path, Path]:
    from timbertwin.cli import main as cli

    if plan is None:
        cli(["design", "--out", str(tmp / "design"), "--no-meshes", "--no-drawing", "--json"])
        plan = tmp / "design" / "plan.json"
    if skill is None:
        cli(["teach", "--out", str(tmp / "demo.npz"), "--seed", "0", "--json"])
        cli(["learn", str(tmp / "demo.npz"), "--out", str(tmp / "skill.json"), "--json"])
        skill = tmp / "skill.json"
    return plan, skill


def _screws_line(sc: dict[str, Any]) -> str:
    """``24 driven, 1 by hand (S17 J24), 0 left for the human, 0 not driven; the layers
    at most 3.1 mm apart where judged``."""

    def named(k: str) -> str:
        names = sc.get(k) or []
        uniq = sorted(set(names))
        return f"{len(names)}" + (f" ({', '.join(uniq)})" if uniq else "")

    gap = sc.get("max_gap_mm")
    return (
        f"{sc['driven']} driven, {named('by_hand')} by hand, {named('left_for_hand')} left for "
        f"the human, {named('not_driven')} not driven; the layers at most "
        f"{'n/a' if gap is None else f'{gap:.1f} mm'} apart where judged"
    )


def _failed(summary: dict[str, Any]) -> str:
    out = []
    for r in summary.get("ran_now", []):
        if r["status"] == "failed":
            msg = r["message"].split(";")[0][:70]
            out.append(f"{r['index'] + 1}:{msg}")
    return "; ".join(out)


def table(results: dict[str, dict[Any, dict[str, Any]]]) -> str:
    """The per-arm Markdown table of BENCHMARKS.md from the summaries (``--json``)."""
    import collections

    out = [
        "| arm | complete builds | studs placed | false accepts | robot contacts | "
        "failed steps (builds) | steps assisted | wall per build (median, range) | "
        "simulated (median), RTF |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for arm, seeds in results.items():
        rs = list(seeds.values())
        if not rs:
            continue
        complete = sum(r["studs_placed"] == r["studs_total"] for r in rs)
        placed = sum(r["studs_placed"] for r in rs)
        total = sum(r["studs_total"] for r in rs)
        fails: collections.Counter[str] = collections.Counter()
        for r in rs:
            for x in r.get("ran_now", []):
                if x["status"] == "failed":
                    fails[f"{x['index'] + 1} {x['stud']}"] += 1
        failed = ", ".join(
            f"{k} ({v})" if v > 1 else k
            for k, v in sorted(fails.items(), key=lambda kv: int(kv[0].split()[0]))
        )
        walls = [r["bench_wall_s"] for r in rs]
        mw = statistics.median(walls)
        ms = statistics.median(r.get("sim_time_s", float("nan")) for r in rs)
        contacts = sum(r.get("robot_contacts", 0) for r in rs)
        hit = sum(r.get("robot_contacts", 0) > 0 for r in rs)
        assisted = sum(_assisted(r) for r in rs)
        out.append(
            f"| `{arm}` | {complete}/{len(rs)} | {placed}/{total} | "
            f"{sum(r['false_accepts'] for r in rs)} in "
            f"{sum(r['steps_requested'] for r in rs)} steps | {contacts} ({hit} builds) | "
            f"{failed or 'none'} | {assisted} | {mw:.0f} s ({min(walls):.0f}-{max(walls):.0f}) | "
            f"{ms:.0f} s, {ms / mw:.1f} |"
        )
    return "\n".join(out)


def _assisted(summary: dict[str, Any]) -> int:
    return sum(x["status"] == "assisted" for x in summary.get("ran_now", []))


def two_robot_table(results: dict[str, dict[Any, dict[str, Any]]]) -> str:
    """Per arm, the builds on the two robots' timeline (``summary["two_robots"]``): the
    steps one after another against two robots at once (medians), the share saved, the
    overlapping steps of the two robots and the least clearance between what they swept."""
    out = [
        "| arm | one at a time (median) | two robots at once (median) | saved (median, range) "
        "| overlapping step pairs (all builds) | least clearance between the robots |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for arm, seeds in results.items():
        tr = [r["two_robots"] for r in seeds.values() if r.get("two_robots")]
        if not tr:
            continue
        saved = [100.0 * t["saved_share"] for t in tr]
        pairs = sum(len(t.get("concurrent_pairs", [])) for t in tr)
        cl = [t["min_clearance_m"] for t in tr if t.get("min_clearance_m") is not None]
        least = f"{1e3 * min(cl):.0f} mm" if cl else "n/a"
        out.append(
            f"| `{arm}` | {statistics.median(t['sequential_s'] for t in tr):.0f} s | "
            f"{statistics.median(t['two_robots_s'] for t in tr):.0f} s | "
            f"{statistics.median(saved):.1f} % ({min(saved):.1f}-{max(saved):.1f}) | "
            f"{pairs} | {least} |"
        )
    return "\n".join(out)


def main() -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--seeds", default=None, help="comma-separated (default REPORT_SEEDS, 161-170)")
    ap.add_argument("--arms", default=",".join(a for a in ARMS if a not in OPT_IN_ARMS))
    ap.add_argument("--profile", default="paper")
    ap.add_argument("--db", type=Path, default=Path("assembly_bench.db"))
    ap.add_argument("--plan", type=Path, default=None, help="plan.json (default: design one)")
    ap.add_argument("--skill", type=Path, default=None, help="skill file (default: teach one)")
    ap.add_argument("--json", type=Path, default=None, help="write every summary here")
    ap.add_argument(
        "--table",
        type=Path,
        nargs="+",
        default=None,
        help="print the Markdown table of these --json files (runs merged) and stop",
    )
    args = ap.parse_args()
    if args.table:
        merged: dict[str, dict[Any, dict[str, Any]]] = {}
        for f in args.table:
            for arm, seeds in json.loads(f.read_text()).items():
                merged.setdefault(arm, {}).update(seeds)
        print(table(merged))
        print()
        print(two_robot_table(merged))
        return 0

    from timbertwin.cli.assemble import load_plan
    from timbertwin.twin.sim.assembly_run import run_plan_assembly
    from timbertwin.twin.skill import load_skill

    seeds = tuple(int(s) for s in args.seeds.split(",")) if args.seeds else REPORT_SEEDS
    for label, group in (("tuning", TUNING_SEEDS), ("seen (reported and diagnosed)", SEEN_SEEDS)):
        if used := sorted(set(seeds) & set(group)):
            print(f"warning: seeds {used} are {label} seeds: not for reporting")
    arms = [a.strip() for a in args.arms.split(",") if a.strip()]
    unknown = [a for a in arms if a not in ARMS]
    if unknown:
        ap.error(f"unknown arms {unknown}; choose from {list(ARMS)}")
    tmp = Path(tempfile.mkdtemp(prefix="tt-bench-assembly-"))
    plan_path, skill_path = _files(tmp, args.plan, args.skill)
    plan, skill = load_plan(plan_path), load_skill(skill_path)
    from timbertwin.twin.resume import sha256_of_json

    digest = sha256_of_json({"plan": json.loads(plan.to_json()), "skill": skill.to_dict()})[:10]
    results: dict[str, dict[int, dict[str, Any]]] = {a: {} for a in arms}
    print(
        f"{'seed':>4} {'arm':<15} {'steps':>6} {'studs placed':>12} {'physics':>8} {'FA':>3} "
        f"{'wall s':>7} {'sim s':>6} {'contacts':>8}  failed steps"
    )
    from timbertwin.store import open_store

    for seed in seeds:
        for arm in arms:
            opt = ARMS[arm]
            # the plan's and the skill's content in the name: a stored build of another
            # design at the same seed and arm is not this one's
            name = f"bench-{args.profile}-{arm}-seed{seed}-{digest}"
            with open_store(str(args.db)) as store:
                done = store.find_assembly(name)
            if done is not None and done.status != "running" and done.summary:
                # one build per seed and arm: a stored one is reported, not resumed (a
                # resume would give its failed steps a second chance)
                s = {**done.summary, "ran_now": [], "bench_wall_s": done.summary["wall_time_s"]}
                results[arm][seed] = s
                print(f"{seed:>4} {arm:<15} (stored) {s['studs_placed']}/{s['studs_total']}")
                continue
            t0 = time.perf_counter()
            s = run_plan_assembly(
                plan,
                skill,
                db=str(args.db),
                name=name,
                plan_source=str(plan_path),
                skill_source=str(skill_path),
                profile=args.profile,
                seed=seed,
                collaboration=bool(opt["collaboration"]),
                targets=str(opt["targets"]),
                place_physics=bool(opt.get("place_physics", False)),
                plan_studs=bool(opt.get("plan_studs", False)),
                feed_pick=bool(opt.get("feed_pick", False)),
                stop_on_failure=False,
                as_built_path=str(tmp / f"as_built-{arm}-{seed}.json"),
            )
            s["bench_wall_s"] = time.perf_counter() - t0
            results[arm][seed] = s
            print(
                f"{seed:>4} {arm:<15} {s['steps_completed']:>3}/{s['steps_requested']:<2} "
                f"{s['studs_placed']:>6}/{s['studs_total']:<5} "
                f"{s['studs_placed_physics']:>3}/{s['studs_physics']:<4} {s['false_accepts']:>3} "
                f"{s['bench_wall_s']:>7.0f} {s['sim_time_s']:>6.0f} {s['robot_contacts']:>8}  "
                f"{_failed(s)}",
                flush=True,
            )
            sc = s.get("screws")
            if sc:
                print(f"{'':>20} screws: {_screws_line(sc)}", flush=True)
            tr = s.get("two_robots") or {}
            if tr:
                cl = tr.get("min_clearance_m")
                print(
                    f"{'':>20} two robots at once: {tr['two_robots_s']:.0f} s against "
                    f"{tr['sequential_s']:.0f} s one at a time "
                    f"({100 * tr['saved_share']:.1f} % saved), "
                    f"{len(tr.get('concurrent_pairs', []))} overlapping step pairs, least "
                    f"clearance {'n/a' if cl is None else f'{1e3 * cl:.0f} mm'}; "
                    f"{_assisted(s)} steps assisted",
                    flush=True,
                )
    print("\nper arm:")
    for arm in arms:
        rs = list(results[arm].values())
        complete = sum(r["studs_placed"] == r["studs_total"] for r in rs)
        fa = sum(r["false_accepts"] for r in rs)
        wall = statistics.median(r["bench_wall_s"] for r in rs)
        sim = statistics.median(r.get("sim_time_s", float("nan")) for r in rs)
        contacts = sum(r.get("robot_contacts", 0) for r in rs)
        screws = [r["screws"] for r in rs if r.get("screws")]
        if screws:
            gaps = [x["max_gap_mm"] for x in screws if x.get("max_gap_mm") is not None]
            total = {
                "driven": sum(x["driven"] for x in screws),
                **{
                    k: [n for x in screws for n in x[k]]
                    for k in ("by_hand", "left_for_hand", "not_driven")
                },
                "max_gap_mm": max(gaps) if gaps else None,
            }
            print(f"  {arm:<15} screws over the builds: {_screws_line(total)}")
        print(
            f"  {arm:<15} complete builds {complete}/{len(rs)}, false accepts {fa}, "
            f"robot contacts {contacts}, median wall {wall:.0f} s per build, simulated "
            f"{sim:.0f} s (RTF {sim / wall:.2f})"
        )
        for source in ("physics", "drawn"):
            rows = [d for r in rs for d in r["deviations"] if d["source"] == source]
            if not rows:
                continue
            tm = [d["true_deviation_mm"] for d in rows]
            td = [d["true_deviation_deg"] for d in rows]
            mm = [d["deviation_mm"] for d in rows]
            print(
                f"    {source:<8} {len(rows):>3} studs: true deviation from the design median "
                f"{statistics.median(tm):.2f} mm / {statistics.median(td):.2f}° (max "
                f"{max(tm):.2f} mm / {max(td):.2f}°); measured median "
                f"{statistics.median(mm):.2f} mm"
            )
    if args.json is not None:
        args.json.write_text(json.dumps(results, indent=1, default=float))
    print(f"plan {plan_path}, skill {skill_path}, store {args.db}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
