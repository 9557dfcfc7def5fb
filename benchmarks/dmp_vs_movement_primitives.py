"""Benchmark: timbertwin.dmp against movement_primitives 0.9.1 (same process, same data).

Demonstration: 1000 samples over 2 s, a minimum-jerk position (0.42 m) plus a 120°
rotation about an axis that turns along the path (at rest at both ends). For 10 and
50 basis functions per dimension it measures:

* fit time (``CartesianDMP.fit`` vs ``CartesianDMP.imitate``);
* full rollout time at dt = 2 ms (``rollout`` vs ``open_loop``, Cython and Python paths);
* single-step latency (timbertwin: ``ForceCoupling.update`` + ``step``; movement_primitives:
  ``step`` without coupling), median and 99th percentile;
* reproduction RMSE against the demonstration [mm, deg];
* for 100 random goal poses, the RMSE of the rigidly re-posed rollout against the
  rigidly re-posed demonstration (movement_primitives has no re-posing: its
  ``configure(start_y, goal_y)`` with the re-posed start and goal is measured instead);
* timbertwin only: 1000 goals in one ``rollout_batch`` call.

Usage::

    python benchmarks/dmp_vs_movement_primitives.py [--repeats 3] [--json]

movement_primitives' ``CartesianDMP`` imports pytransform3d; without it the peer
columns are reported as unavailable. Times are medians over ``--repeats`` runs (each
itself a median of several calls); the machine may be shared, re-measure on an idle one.
"""

from __future__ import annotations

import argparse
import gc
import json
import statistics
import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from timbertwin.dmp import CartesianDMP, ForceCoupling
from timbertwin.spatial import (
    Pose,
    quat_angle,
    quat_mul,
    quat_slerp,
    quat_wxyz_from_axis_angle,
    random_quat_wxyz,
)

DT = 0.002
N_GOALS = 100
N_BATCH = 1000


def demonstration() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """t (1000,), position (1000, 3) [m], quat_wxyz (1000, 4)."""
    t = np.linspace(0.0, 2.0, 1000)
    u = t / 2.0
    s = 10 * u**3 - 15 * u**4 + 6 * u**5
    p = np.array([0.5, -0.2, 0.3]) + s[:, None] * np.array([0.3, 0.25, -0.15])
    axis = np.stack([np.cos(s), np.sin(s), 0.5 + 0 * s], 1)
    q = quat_mul(quat_wxyz_from_axis_angle(axis, np.deg2rad(120.0) * s), [0.0, 1.0, 0.0, 0.0])
    return t, p, q


def errors(
    t_roll: np.ndarray,
    p_roll: np.ndarray,
    q_roll: np.ndarray,
    t: np.ndarray,
    p: np.ndarray,
    q: np.ndarray,
) -> tuple[float, float]:
    """RMSE [mm], [deg] of a rollout, interpolated at the demonstration's times, vs the demo."""
    pi = np.stack([np.interp(t, t_roll, p_roll[:, i]) for i in range(3)], 1)
    i = np.clip(np.searchsorted(t_roll, t), 1, t_roll.size - 1)
    w = (t - t_roll[i - 1]) / (t_roll[i] - t_roll[i - 1])
    qi = quat_slerp(q_roll[i - 1], q_roll[i], w)
    e_p = np.linalg.norm(pi - p, axis=1) * 1e3
    e_q = np.rad2deg(quat_angle(qi, q))
    return float(np.sqrt(np.mean(e_p**2))), float(np.sqrt(np.mean(e_q**2)))


def timed(f: Callable[[], Any], n: int) -> float:
    """Median wall time [s] of n calls."""
    out = []
    for _ in range(n):
        t0 = time.perf_counter()
        f()
        out.append(time.perf_counter() - t0)
    return statistics.median(out)


def random_goals(rng: np.random.Generator, n: int, around: Pose) -> list[Pose]:
    pos = around.position + rng.uniform(-0.5, 0.5, (n, 3))
    return [Pose(p, q) for p, q in zip(pos, random_quat_wxyz(rng, (n,)), strict=True)]


def bench_timbertwin(n_basis: int) -> dict[str, float]:
    t, p, q = demonstration()
    r: dict[str, float] = {}
    r["fit_ms"] = 1e3 * timed(lambda: CartesianDMP.fit(t, p, q, n_basis=n_basis), 20)
    dmp = CartesianDMP.fit(t, p, q, n_basis=n_basis)
    r["rollout_ms"] = 1e3 * timed(lambda: dmp.rollout(dt=DT), 20)
    traj = dmp.rollout(dt=DT)
    r["repro_rmse_mm"], r["repro_rmse_deg"] = errors(traj.t, traj.position, traj.quat_wxyz, t, p, q)
    # Step latency with force coupling, over a run and a settle of 4 s (2000 steps).
    fc = ForceCoupling(
        kp_force=0.005, ki_force=0.05, kp_torque=0.05, ki_torque=0.5, cutoff_hz=30.0,
        dead_band_force_n=1.0, dead_band_torque_nm=0.1, integral_limit_force=20.0,
        integral_limit_torque=2.0, max_force_term=0.05, max_torque_term=0.1,
    )  # fmt: skip
    rng = np.random.default_rng(1)
    wrenches = rng.normal(scale=[5, 5, 5, 0.5, 0.5, 0.5], size=(2000, 6))
    lat = np.empty(2000)
    state = dmp.initial_state()
    clock = time.perf_counter_ns
    for k in range(2000):
        w = wrenches[k]
        t0 = clock()
        c = fc.update(w, DT)
        dmp.step(state, DT, c)
        lat[k] = clock() - t0
    r["step_median_us"] = float(np.median(lat) / 1e3)
    r["step_p99_us"] = float(np.percentile(lat, 99) / 1e3)
    # Rigid re-posing to random goals vs the rigidly re-posed demonstration.
    goals = random_goals(np.random.default_rng(7), N_GOALS, dmp.goal)
    e_p, e_q = [], []
    for g in goals:
        tr = dmp.modulated(g, method="rigid").rollout(dt=DT)
        p_new, q_new = dmp.transform_demonstration(p, q, g)
        a, b = errors(tr.t, tr.position, tr.quat_wxyz, t, p_new, q_new)
        e_p.append(a)
        e_q.append(b)
    r["repose_rmse_max_mm"], r["repose_rmse_max_deg"] = max(e_p), max(e_q)
    r["repose_rmse_min_mm"] = min(e_p)
    gb = random_goals(np.random.default_rng(8), N_BATCH, dmp.goal)
    gp = np.stack([g.position for g in gb])
    gq = np.stack([g.quat_wxyz for g in gb])
    r["batch_1000_s"] = timed(lambda: dmp.rollout_batch(gp, gq, dt=DT), 3)
    return r


def bench_movement_primitives(n_basis: int) -> dict[str, float]:
    from movement_primitives.dmp import CartesianDMP as MPCartesianDMP

    t, p, q = demonstration()
    y = np.hstack([p, q])  # movement_primitives: (x, y, z, qw, qx, qy, qz)

    def make() -> Any:
        return MPCartesianDMP(execution_time=2.0, dt=DT, n_weights_per_dim=n_basis)

    def fit() -> Any:
        d = make()
        d.imitate(t, y)
        return d

    r: dict[str, float] = {}
    r["fit_ms"] = 1e3 * timed(fit, 5)
    d = fit()
    d.configure(start_y=y[0], goal_y=y[-1])
    r["rollout_ms"] = 1e3 * timed(d.open_loop, 5)
    r["rollout_python_ms"] = 1e3 * timed(
        lambda: d.open_loop(step_function="rk4", quaternion_step_function="python"), 3
    )
    tr, yr = d.open_loop()
    r["repro_rmse_mm"], r["repro_rmse_deg"] = errors(tr, yr[:, :3], yr[:, 3:], t, p, q)
    d.reset()
    last_y, last_yd = y[0].copy(), np.zeros(6)
    lat = np.empty(2000)
    clock = time.perf_counter_ns
    for k in range(2000):
        t0 = clock()
        last_y, last_yd = d.step(last_y, last_yd)
        lat[k] = clock() - t0
    r["step_median_us"] = float(np.median(lat) / 1e3)
    r["step_p99_us"] = float(np.percentile(lat, 99) / 1e3)
    ours = CartesianDMP.fit(t, p, q, n_basis=10)  # only for the re-posing map
    goals = random_goals(np.random.default_rng(7), N_GOALS, ours.goal)
    e_p, e_q = [], []
    for g in goals:
        p_new, q_new = ours.transform_demonstration(p, q, g)
        d.configure(start_y=np.r_[p_new[0], q_new[0]], goal_y=np.r_[p_new[-1], q_new[-1]])
        tr, yr = d.open_loop()
        a, b = errors(tr, yr[:, :3], yr[:, 3:], t, p_new, q_new)
        e_p.append(a)
        e_q.append(b)
    r["repose_rmse_max_mm"], r["repose_rmse_max_deg"] = max(e_p), max(e_q)
    r["repose_rmse_min_mm"] = min(e_p)
    return r


def peer_status() -> str:
    try:
        import movement_primitives
        from movement_primitives.dmp import CartesianDMP as _  # noqa: F401
    except ImportError as e:
        return f"unavailable ({e})"
    try:
        import movement_primitives.dmp_fast  # noqa: F401
    except ImportError:
        return "available, Cython extension NOT built (open_loop uses Python)"
    return "available, Cython extension built"


def row(label: str, a: str, b: str, ratio: str) -> str:
    """One markdown table row."""
    return f"| {label:40s} | {a:>12s} | {b:>19s} | {ratio:>7s} |"


def median_of(runs: list[dict[str, float]]) -> dict[str, float]:
    return {k: statistics.median(r[k] for r in runs) for k in runs[0]}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=3, help="runs per measurement (median)")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args(argv)
    status = peer_status()
    have_peer = status.startswith("available")
    results: dict[str, Any] = {"movement_primitives": status, "dt_s": DT, "n_goals": N_GOALS}
    for nb in (10, 50):
        ours = median_of([bench_timbertwin(nb) for _ in range(args.repeats)])
        peer = (
            median_of([bench_movement_primitives(nb) for _ in range(args.repeats)])
            if have_peer
            else {}
        )
        results[f"n_basis_{nb}"] = {"timbertwin": ours, "movement_primitives": peer}
    if args.json:
        print(json.dumps(results))
        return 0
    print(f"movement_primitives: {status}; dt = {DT * 1e3:g} ms; repeats = {args.repeats}")
    rows = [
        ("fit [ms]", "fit_ms", "{:.2f}"),
        ("rollout, Cython path for mp [ms]", "rollout_ms", "{:.2f}"),
        ("rollout, mp Python path [ms]", "rollout_python_ms", "{:.1f}"),
        ("step median (tt: +ForceCoupling) [µs]", "step_median_us", "{:.1f}"),
        ("step p99 (tt: +ForceCoupling) [µs]", "step_p99_us", "{:.1f}"),
        ("reproduction RMSE [mm]", "repro_rmse_mm", "{:.4f}"),
        ("reproduction RMSE [deg]", "repro_rmse_deg", "{:.4f}"),
        ("re-posed RMSE, worst of 100 [mm]", "repose_rmse_max_mm", "{:.4f}"),
        ("re-posed RMSE, best of 100 [mm]", "repose_rmse_min_mm", "{:.4f}"),
        ("re-posed RMSE, worst of 100 [deg]", "repose_rmse_max_deg", "{:.4f}"),
        ("1000 goals, one batch call [s]", "batch_1000_s", "{:.3f}"),
    ]
    for nb in (10, 50):
        res = results[f"n_basis_{nb}"]
        ours, peer = res["timbertwin"], res["movement_primitives"]
        print(f"\nn_basis = {nb}")
        print(row("metric", "timbertwin", "movement_primitives", "ratio"))
        print(f"|{'-' * 42}|{'-' * 13}:|{'-' * 20}:|{'-' * 8}:|")
        for label, key, fmt in rows:
            a = fmt.format(ours[key]) if key in ours else "-"
            b = fmt.format(peer[key]) if key in peer else "-"
            ratio = "-"
            if key in ours and key in peer and ours[key] > 0:
                x = peer[key] / ours[key]
                ratio = f"{x:.1f}×" if x < 1000 else f"{x:.0e}×"
            elif key == "rollout_python_ms" and key in peer:
                ratio = f"{peer[key] / ours['rollout_ms']:.1f}×"
            print(row(label, a, b, ratio))
    print("\nratio = movement_primitives / timbertwin (time or error; > 1 favours timbertwin)")
    return 0


if __name__ == "__main__":
    gc.collect()
    sys.exit(main())
