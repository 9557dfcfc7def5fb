"""The twin's live state: a snapshot the simulation thread publishes, latest wins.

The control loop never waits for a viewer: :class:`LiveState.publish` swaps in a new
dictionary under a lock held for a few assignments, and every stream client reads the
latest one at its own pace (a slow client skips frames; it never holds the loop).
:class:`ObservedRobot` wraps the robot of an assembly step and publishes, at most
``publish_hz`` times per wall-clock second, the joints, the wrench and the pose of the
stud in the gripper; between publications its cost is one clock read per control tick.
"""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from timbertwin.robot.ur10e import DH_A_M, DH_ALPHA_RAD, DH_D_M, READY_JOINTS_RAD
from timbertwin.server.jsonio import to_jsonable
from timbertwin.spatial import Pose

#: Decimals the stream's numbers keep (1 µm, 1e-6 rad, 1e-6 N): what a viewer can show,
#: in about half the bytes of a float's shortest repr (17 significant digits).
STREAM_DECIMALS = 6


def rounded(obj: Any, decimals: int = STREAM_DECIMALS) -> Any:
    """JSON data (dicts, lists, numbers, strings) with every float rounded to
    ``decimals`` places; the rest as it is."""
    if isinstance(obj, float):
        return round(obj, decimals)
    if isinstance(obj, dict):
        return {k: rounded(v, decimals) for k, v in obj.items()}
    if isinstance(obj, list):
        return [rounded(v, decimals) for v in obj]
    return obj


class LiveState:
    """The latest snapshot of the twin (a plain JSON-able dict) and its sequence number."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._seq = 0
        self._snap: dict[str, Any] = {"seq": 0, "t_wall": time.time()}
        self._json: tuple[int, str] = (-1, "{}")
        #: per field, the value last serialised and its JSON text
        self._field_json: dict[str, tuple[Any, str]] = {}

    def publish(self, **fields: Any) -> None:
        """Merge ``fields`` into a new snapshot (copy on write: readers keep theirs)."""
        with self._lock:
            snap = dict(self._snap)
            snap.update(fields)
            self._seq += 1
            snap["seq"] = self._seq
            snap["t_wall"] = time.time()
            self._snap = snap

    def latest(self) -> dict[str, Any]:
        """The current snapshot (do not modify it)."""
        return self._snap

    def latest_json(self) -> str:
        """The current snapshot as strict JSON text, serialised once per snapshot, its
        floats to :data:`STREAM_DECIMALS` places (:func:`rounded`).

        A field whose value is the object serialised last time keeps its text: the
        assembly's state (most of a frame) changes at a step's events, the robots'
        joints at every sample. Published values are never modified (copy on write),
        so the same object has the same text.
        """
        snap = self._snap
        seq, text = self._json
        if seq != snap["seq"]:
            kept: dict[str, tuple[Any, str]] = {}
            parts = []
            for k, v in snap.items():
                hit = self._field_json.get(k)
                if hit is None or hit[0] is not v:
                    data = rounded(to_jsonable(v))
                    hit = (v, json.dumps(data, separators=(",", ":"), allow_nan=False))
                kept[k] = hit
                parts.append(f"{json.dumps(str(k))}:{hit[1]}")
            self._field_json = kept
            text = "{" + ",".join(parts) + "}"
            self._json = (snap["seq"], text)
        return text


def link_points_world(T_world_base: Pose, joints: Any) -> list[list[float]]:
    """The UR10e's DH frame origins 0..6 in the world [m], (7, 3): the arm as a polyline."""
    T = T_world_base.as_matrix()
    pts = [T[:3, 3].tolist()]
    for a, d, alpha, q in zip(DH_A_M, DH_D_M, DH_ALPHA_RAD, joints, strict=True):
        ct, st, ca, sa = np.cos(q), np.sin(q), np.cos(alpha), np.sin(alpha)
        A = np.array(
            [
                [ct, -st * ca, st * sa, a * ct],
                [st, ct * ca, -ct * sa, a * st],
                [0.0, sa, ca, d],
                [0.0, 0.0, 0.0, 1.0],
            ]
        )
        T = T @ A
        pts.append(T[:3, 3].tolist())
    return pts


def ready_robots(plan: Any) -> dict[str, dict[str, Any]]:
    """Every robot of the plan's cell at its ready joints."""
    q = np.asarray(READY_JOINTS_RAD, dtype=np.float64)
    return {
        r.name: {"joints": q.tolist(), "links_world": link_points_world(r.T_world_base, q)}
        for r in plan.cell.robots
    }


class ObservedRobot:
    """A robot that publishes its state while the twin drives it; otherwise the robot.

    Every attribute is the wrapped robot's; the calls of a control loop
    (``servo_cartesian_pq``, ``servo_joints``) and of the cell's moves also call
    ``tick`` afterwards, which calls ``on_sample(robot)`` at most ``publish_hz`` times
    per wall-clock second and may raise (an abort) to stop the loop.
    """

    def __init__(
        self,
        robot: Any,
        on_sample: Callable[[Any], None],
        *,
        publish_hz: float = 60.0,
        check: Callable[[], None] | None = None,
    ) -> None:
        self._robot = robot
        self._on_sample = on_sample
        self._period = 1.0 / publish_hz
        self._next = 0.0
        self._check = check

    def __getattr__(self, name: str) -> Any:
        return getattr(self._robot, name)

    def tick(self) -> None:
        now = time.perf_counter()
        if now < self._next:
            return
        self._next = now + self._period
        if self._check is not None:
            self._check()
        self._on_sample(self._robot)

    def servo_cartesian_pq(self, position: Any, quat_wxyz: Any) -> None:
        self._robot.servo_cartesian_pq(position, quat_wxyz)
        self.tick()

    def servo_cartesian(self, T_world_tcp: Any) -> None:
        self._robot.servo_cartesian(T_world_tcp)
        self.tick()

    def servo_joints(self, joints: Any) -> None:
        self._robot.servo_joints(joints)
        self.tick()

    def move_joints(self, *args: Any, **kwargs: Any) -> None:
        self._robot.move_joints(*args, **kwargs)
        self.tick()

    def move_linear(self, *args: Any, **kwargs: Any) -> None:
        self._robot.move_linear(*args, **kwargs)
        self.tick()

    def step_idle(self, *args: Any, **kwargs: Any) -> None:
        self._robot.step_idle(*args, **kwargs)
        self.tick()

    def set_gripper(self, closed: bool) -> None:
        self._robot.set_gripper(closed)
        self.tick()
