"""Print a hash of ``plan.json`` (or the refusal) for 29 designs, to show that a change
meant to be only faster leaves the planner's outputs byte-identical: run it before and
after and ``diff`` the two outputs.

    python tools/plan_hashes.py > before.txt   # ... change ...
    python tools/plan_hashes.py > after.txt && diff before.txt after.txt
"""

import hashlib
import itertools
import math
from typing import Literal

from timbertwin.cli.design import ur10e_motion
from timbertwin.design.michell import hencky_net, spiral_net
from timbertwin.design.planner import plan_design
from timbertwin.design.reciprocal import reciprocal_structure
from timbertwin.errors import DesignError

cases = [("h", 2.2, 50, 4, "default", True), ("h", 2.2, 50, 4, "auto", False)]
for d, a, n in itertools.product((1.2, 1.6, 2.0), (30, 40, 50), (2, 3)):
    cases.append(("h", d, a, n, "default", False))
for r, a, n in itertools.product((0.5, 0.8), (35, 50), (2, 3)):
    cases.append(("s", r, a, n, "default", n == 3))
cases.append(("h", 1.6, 40, 3, "auto", False))
motion = ur10e_motion()
for c in cases:
    kind, p, a, n, place, prop = c
    net = (hencky_net if kind == "h" else spiral_net)(p, math.radians(a), n)
    try:
        rs = reciprocal_structure(net)
        where: Literal["default", "auto"] = "auto" if place == "auto" else "default"
        pd = plan_design(rs, motion=motion, place=where, propose_robots=prop)
        h = hashlib.sha256(pd.plan.to_json().encode()).hexdigest()[:16]
    except DesignError as e:
        h = "ERR " + str(e)[:60]
    print(c, h, flush=True)
