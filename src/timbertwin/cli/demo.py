"""``timbertwin demo``: the whole pipeline on the embedded defaults.

1. design a Michell truss with interlocking cross-lap joints and its assembly plan;
2. teach the joint in the simulated cell (a simulated operator in free drive, eq. 1,
   then the replay for the wrench, eq. 2);
3. learn the Cartesian DMP skill (eqs. 3–8);
4. run the randomized campaign (default 100 executions at random poses, with force
   adaptation and, as the ablation, without) under the ``paper`` disturbance profile;
5. assemble the whole truss in the simulated cell through the twin's sequencer
   (evaluation, retry, collaboration mode; each stud localized and the later steps
   aimed at the structure as built);
6. write the report (figures + HTML) and keep everything in the database.

Everything goes to ``--out`` (default ``timbertwin_out``) and the SQLite database
``--db`` (default ``timbertwin_out/timbertwin.db``). Running it again resumes the
campaign and the assembly where they stopped.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

from timbertwin.cli._common import add_json_option, output_dir, print_json, strict_json


def add_parser(sub: Any) -> argparse.ArgumentParser:
    p: argparse.ArgumentParser = sub.add_parser(
        "demo",
        help="run the whole pipeline on the embedded defaults",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--out", type=Path, default=Path("timbertwin_out"), help="output folder")
    p.add_argument(
        "--db", default=None, help="database URL or SQLite path (default: OUT/timbertwin.db)"
    )
    p.add_argument("-n", "--n", type=int, default=100, help="campaign executions per arm")
    p.add_argument("--workers", type=int, default=2, help="campaign worker processes")
    p.add_argument("--seed", type=int, default=0, help="seed of everything random")
    p.add_argument(
        "--assemble-steps",
        type=int,
        default=None,
        help="how many of the plan's first steps to assemble (a count; default: all, the "
        "whole truss)",
    )
    add_json_option(p)
    return p


def _sub(argv: list[str]) -> tuple[Any, Any]:
    from timbertwin.cli import build_parser

    args = build_parser().parse_args(argv)
    return args, args._run


def _say(json_mode: bool, text: str) -> None:
    if not json_mode:
        print(text, flush=True)


def run(args: argparse.Namespace) -> int:
    import contextlib
    import io

    from timbertwin.cli.assemble import run_assembly
    from timbertwin.cli.campaign import run_campaign_cli, store_demonstration
    from timbertwin.cli.report import print_summary
    from timbertwin.demo import load_demonstration
    from timbertwin.design.exchange import plan_from_json
    from timbertwin.store import open_store

    out: Path = output_dir(args.out)
    db = args.db or f"sqlite:///{(out / 'timbertwin.db').resolve()}"
    quiet = bool(args.json)
    t_start = time.perf_counter()
    timings: dict[str, float] = {}
    files: dict[str, str] = {}

    def stage(name: str, argv: list[str]) -> None:
        t0 = time.perf_counter()
        a, fn = _sub(argv)
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf) if quiet else contextlib.nullcontext():
            code = fn(a)
        if code != 0:
            raise SystemExit(f"timbertwin demo: stage {name} failed (exit {code})")
        timings[name] = time.perf_counter() - t0

    _say(quiet, "[1/6] design: Michell truss, reciprocal studs, joints, assembly plan")
    stage("design", ["design", "--out", str(out / "design")])
    files["plan"] = str(out / "design" / "plan.json")
    files["drawing"] = str(out / "design" / "truss.png")

    _say(
        quiet,
        "[2/6] teach: simulated operator guides the arm in free drive (eq. 1), replay (eq. 2)",
    )
    demo_path = out / "demonstration.csv"
    stage("teach", ["teach", "--out", str(demo_path), "--seed", str(args.seed)])
    files["demonstration"] = str(demo_path)

    _say(quiet, "[3/6] learn: Cartesian DMP (position + quaternion, one phase)")
    skill_path = out / "skill.json"
    stage("learn", ["learn", str(demo_path), "--out", str(skill_path)])
    files["skill"] = str(skill_path)

    with open_store(db) as store:
        name = f"demo-demonstration-seed{args.seed}"
        demonstration_id = store_demonstration(store, name, load_demonstration(demo_path))
        store.add_skill("insertion", json.loads(skill_path.read_text()), demonstration_id)

    _say(
        quiet, f"[4/6] campaign: {args.n} executions x 2 arms (adaptive, position), profile 'paper'"
    )
    t0 = time.perf_counter()
    summary = run_campaign_cli(
        skill_path,
        db=db,
        name=f"demo-paper-n{args.n}-seed{args.seed}",
        n=args.n,
        profile="paper",
        seed=args.seed,
        workers=args.workers,
        demonstration_id=demonstration_id,
        report_dir=out / "report",
        progress=not quiet,
    )
    timings["campaign"] = time.perf_counter() - t0
    files["report"] = summary["report"]
    if not quiet:
        print_summary(summary)

    plan = plan_from_json((out / "design" / "plan.json").read_text(encoding="utf-8"))
    k = 0
    for s in plan.steps[: args.assemble_steps]:
        if s.robot is None:
            break
        k += 1
    assembly: dict[str, Any] = {"steps_requested": 0, "status": "skipped"}
    if k == 0:
        _say(quiet, "[5/6] assemble: skipped, the plan's first step is unreachable in the cell")
    else:
        what = "the whole truss" if k == len(plan.steps) else f"the plan's first {k} steps"
        _say(quiet, f"[5/6] assemble: {what} (steps 1-{k}) in the simulated cell")
        t0 = time.perf_counter()
        assembly = run_assembly(
            out / "design" / "plan.json",
            skill_path,
            db=db,
            name=f"demo-assembly-seed{args.seed}",
            steps=k,
            seed=args.seed,
            stop_on_failure=False,
            progress=None if quiet else _print_step,
            render=True,
        )
        timings["assemble"] = time.perf_counter() - t0

    if assembly.get("as_built"):
        files["as_built"] = str(assembly["as_built"])
        files["assembly_report"] = str(assembly["report"])
    if assembly.get("render"):
        files["build_animation"] = str(assembly["render"]["build_overview"])
    _say(quiet, "[6/6] report")
    timings["total"] = time.perf_counter() - t_start
    result = {
        "files": files,
        "database": db,
        "campaign": {
            a: {k2: v[k2] for k2 in ("placed", "n", "success_rate", "false_accepts")}
            for a, v in summary["arms"].items()
        },
        "false_accepts_total": summary.get("false_accepts_total", 0),
        "assembly": {
            k2: assembly.get(k2)
            for k2 in (
                "steps_requested",
                "steps_completed",
                "status",
                "studs_total",
                "studs_placed",
                "false_accepts",
                "as_built",
            )
        },
        "timings_s": timings,
    }
    (out / "demo_summary.json").write_text(strict_json(result, indent=2), encoding="utf-8")
    files["summary"] = str(out / "demo_summary.json")
    if quiet:
        print_json(result)
        return 0
    print(
        f"\nassembly: {assembly.get('steps_completed', 0)}/{assembly.get('steps_requested', 0)} "
        f"steps ({assembly.get('status')}), studs placed {assembly.get('studs_placed', 0)}/"
        f"{assembly.get('studs_total', 0)}"
    )
    if assembly.get("screws"):
        from timbertwin.cli.assemble import _screws_line

        print(f"screws: {_screws_line(assembly['screws'])}")

    print("outputs:")
    for key, path in files.items():
        print(f"  {key:14s} {path}")
    print(f"  {'database':14s} {db}")
    print(f"done in {timings['total']:.0f} s")
    return 0


def _print_step(r: Any) -> None:
    from timbertwin.cli.assemble import _print_step as p

    p(r)
