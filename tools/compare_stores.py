"""Compare two SQLite stores execution by execution: a refactor's proof of no change.

    python tools/compare_stores.py BEFORE.db AFTER.db [--ignore-step-key stud ...]

Every campaign execution (by run index and arm) must have the same verdict, ground
truth, metrics and time series (hashed); every assembly step (in the order recorded)
the same status, attempts and data, apart from the step-data keys named with
``--ignore-step-key`` (fields a change added on purpose). Prints each difference and
exits 1 if there is any.

Used for issue 9 (the twin's layout): a 20-pose campaign (seed 11, both arms) and an
8-step assembly of the default design, run before the first move and after the last::

    timbertwin campaign --skill skill.json -n 20 --seed 11 --workers 1 --db X.db --name c20
    timbertwin assemble plan.json --skill skill.json --steps 8 --db X.db --name a8
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sqlite3
import sys
from typing import Any


def _load(path: str) -> tuple[dict[tuple[int, str], tuple[Any, ...]], list[tuple[Any, ...]]]:
    con = sqlite3.connect(path)
    executions = {
        (ri, arm): (
            json.loads(v),
            json.loads(g),
            json.loads(m),
            hashlib.sha256(ts or b"").hexdigest(),
        )
        for ri, arm, v, g, m, ts in con.execute(
            "select run_index, arm, verdict, ground_truth, metrics, timeseries from executions"
        )
    }
    steps = [
        (i, s, a, json.loads(d))
        for i, s, a, d in con.execute(
            "select step_index, status, attempts, data from assembly_steps order by id"
        )
    ]
    return executions, steps


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("before")
    ap.add_argument("after")
    ap.add_argument("--ignore-step-key", action="append", default=[])
    args = ap.parse_args(argv)
    a_ex, a_st = _load(args.before)
    b_ex, b_st = _load(args.after)
    diffs = 0
    for key in sorted(set(a_ex) | set(b_ex)):
        if key not in a_ex or key not in b_ex:
            print(f"execution {key}: only in one store")
            diffs += 1
            continue
        for name, x, y in zip(
            ("verdict", "ground truth", "metrics", "time series"), a_ex[key], b_ex[key], strict=True
        ):
            if x != y:
                print(f"execution {key}: {name} differs")
                diffs += 1
    if len(a_st) != len(b_st):
        print(f"assembly steps: {len(a_st)} before, {len(b_st)} after")
        diffs += 1
    for x, y in zip(a_st, b_st, strict=False):  # a length difference is reported above
        dx = {k: v for k, v in x[3].items() if k not in args.ignore_step_key}
        dy = {k: v for k, v in y[3].items() if k not in args.ignore_step_key}
        if x[:3] != y[:3] or dx != dy:
            keys = sorted(k for k in set(dx) | set(dy) if dx.get(k) != dy.get(k))
            print(f"step {x[0]}: {x[1:3]} -> {y[1:3]}, data keys differing: {keys}")
            diffs += 1
    print(f"{len(a_ex)} executions, {len(a_st)} steps compared; differences: {diffs}")
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.exit(main())
