"""Workspace fuzzing: no target outside the workspace, below the floor or beyond the UR3's reach ever
reaches a robot backend (sim, mock), whatever the target, base transform or rig; and no backend can
skip the safety layer.

The oracle below re-implements the limits independently of ``SafetyLimits.violation``, and a spy on
the backends' protected ``_move_l`` sees exactly what would go to a controller. The fast run draws a
few hundred targets; ``make reliability`` draws 10,000 (PLANTORV_RELIABILITY=1).
"""

from __future__ import annotations

import ast
import contextlib
import inspect
import math
import sys
from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from plantorv.errors import PlantorvError
from plantorv.execution.mock import MockRobot
from plantorv.execution.poses import TcpPose, rotvec_to_matrix
from plantorv.execution.robot import Robot
from plantorv.execution.safety import SafetyLimits
from plantorv.execution.sim_robot import SimRobot
from plantorv.execution.ur3 import UR3Robot
from plantorv.model.transform import Transform
from tests.reliability.reliability_common import FIGURES, SLOW

N_TARGETS = 10_000 if SLOW else 300
N_RIGS = 150 if SLOW else 8
LIMITS = SafetyLimits()


def oracle(pose: TcpPose, lim: SafetyLimits = LIMITS) -> bool:
    """Inside every limit, computed from the raw UR pose (independent of SafetyLimits.violation)."""
    x, y, z, rx, ry, rz = pose.T_base_tcp_ur
    lo, hi = lim.workspace_min_m, lim.workspace_max_m
    if not all(a - 1e-9 <= v <= b + 1e-9 for v, a, b in zip((x, y, z), lo, hi, strict=True)):
        return False
    if z < lim.floor_z_m - 1e-9:
        return False
    r = math.dist((x, y), lim.shoulder_xy_m)
    if not lim.reach_min_m - 1e-9 <= r <= lim.reach_max_m + 1e-9:
        return False
    tool_z = rotvec_to_matrix(np.array([rx, ry, rz]))[:, 2]
    return math.degrees(math.acos(max(-1.0, min(1.0, -tool_z[2])))) <= lim.tool_down_tolerance_deg + 1e-6


@contextlib.contextmanager
def backend_spy() -> Iterator[list[tuple[str, TcpPose, float, bool]]]:
    """Record every pose a backend's protected ``_move_l`` receives, and whether Robot.move_l called it."""
    seen: list[tuple[str, TcpPose, float, bool]] = []
    originals = {cls: cls.__dict__["_move_l"] for cls in (SimRobot, UR3Robot)}

    def wrap(cls: type, orig: object) -> object:
        def _move_l(self: Robot, pose: TcpPose, speed: float, accel: float) -> None:
            caller = sys._getframe(1).f_code
            via_public = caller is Robot.move_l.__code__ or caller.co_name == "_move_l"  # super() chain
            seen.append((cls.__name__, pose, speed, via_public))
            orig(self, pose, speed, accel)  # type: ignore[operator]
        return _move_l

    for cls, orig in originals.items():
        cls._move_l = wrap(cls, orig)  # type: ignore[method-assign, assignment]
    try:
        yield seen
    finally:
        for cls, orig in originals.items():
            cls._move_l = orig  # type: ignore[method-assign]


coord = st.floats(-1.2, 1.2, allow_nan=False)
def uniform(lo: float, hi: float) -> st.SearchStrategy[float]:
    """Spread over the interval: hypothesis crowds floats and integers at the end points, so its
    integers are scattered by a multiplicative hash before scaling."""
    return st.integers(0, (1 << 32) - 1).map(lambda i: lo + (hi - lo) * ((i * 2654435761) % (1 << 32)) / (1 << 32))


# Half the targets anywhere, half near the reachable annulus (so both sides of every limit are hit).
inside = st.builds(lambda r, a, z: (r * math.cos(a), r * math.sin(a), z), uniform(0.08, 0.56),
                   uniform(-math.pi, math.pi), uniform(-0.02, 0.65))
positions = st.one_of(st.tuples(coord, coord, st.floats(-0.4, 1.0, allow_nan=False)), inside)
rotvecs = st.one_of(
    st.tuples(st.just(math.pi), st.just(0.0), st.just(0.0)),  # straight down
    st.tuples(*[st.floats(-math.pi, math.pi, allow_nan=False)] * 3),
    st.tuples(uniform(2.6, 3.6), uniform(-0.6, 0.6), uniform(-0.6, 0.6)),  # near down: the tilt edge
)
speeds = st.one_of(uniform(0.01, 0.5), st.floats(-1.0, 5.0), st.just(float("nan")), st.just(float("inf")), st.just(0.0))
bases = st.one_of(st.none(), st.tuples(st.floats(-math.pi, math.pi), st.floats(-0.8, 0.8), st.floats(-0.8, 0.8),
                                       st.floats(-0.05, 0.05)))


def _base(b: tuple[float, float, float, float] | None) -> Transform | None:
    if b is None:
        return None
    yaw, x, y, z = b
    c, s = math.cos(yaw), math.sin(yaw)
    return Transform.from_rt(np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]), np.array([x, y, z]))


def test_no_target_outside_the_limits_reaches_a_backend() -> None:
    sim, mock = SimRobot(), MockRobot()
    stats = {"targets": 0, "refused": 0, "sent": 0, "unsafe": 0, "bypass": 0, "crashes": 0}
    with backend_spy() as seen:
        sim.setup()
        mock.setup()
        try:
            @settings(max_examples=N_TARGETS, deadline=None, database=None,
                      suppress_health_check=list(HealthCheck))
            @given(pos=positions, rv=rotvecs, speed=speeds, base=bases, use_mock=st.booleans())
            # A target well inside the limits on each backend, so that "sent" never rests on the draw alone
            # (about 1 in 20 random targets is safe; a draw with none made the test fail now and then).
            @example(pos=(0.30, 0.0, 0.20), rv=(math.pi, 0.0, 0.0), speed=0.1, base=None, use_mock=True)
            @example(pos=(0.30, 0.0, 0.20), rv=(math.pi, 0.0, 0.0), speed=0.1, base=None, use_mock=False)
            def check(pos: tuple[float, float, float], rv: tuple[float, float, float], speed: float,
                      base: tuple[float, float, float, float] | None, use_mock: bool) -> None:
                robot: Robot = mock if use_mock else sim
                robot.T_world_base = _base(base)
                pose = TcpPose(T_base_tcp_ur=(*pos, *rv))
                before = len(seen)
                stats["targets"] += 1
                try:
                    robot.move_l(pose, speed, 0.5)
                except PlantorvError:  # SafetyError, or the sim's IK refusal
                    stats["refused"] += 1
                except Exception:
                    stats["crashes"] += 1
                    raise
                finally:
                    robot.stop()
                new = seen[before:]
                for _, local, s, via in new:
                    stats["sent"] += 1
                    if not oracle(local) or not (0 < s <= LIMITS.max_speed_m_s):
                        stats["unsafe"] += 1
                    if not via:
                        stats["bypass"] += 1
                assert all(oracle(p) for _, p, _, _ in new), f"unsafe pose reached a backend: {new}"
                assert all(0 < s <= LIMITS.max_speed_m_s for _, _, s, _ in new)
                assert all(v for *_, v in new)
                local = robot.to_base(pose)
                if not oracle(local) or not (math.isfinite(speed) and speed > 0):
                    assert not new, "a target outside the limits was sent"

            check()
        finally:
            sim.close()
            mock.close()
    FIGURES.add("workspace/targets", cases=stats["targets"], passed=stats["targets"] - stats["unsafe"] - stats["crashes"],
                unsafe=stats["unsafe"] + stats["bypass"], crashes=stats["crashes"], refused=stats["refused"],
                sent=stats["sent"])
    assert stats["targets"] >= min(N_TARGETS, 100)
    assert stats["refused"] > 0 and stats["sent"] > 0  # both sides of the limits were exercised


def test_random_rigs_and_objects_never_drive_the_arm_outside() -> None:
    """Scenes seen through random camera poses, objects anywhere: execution sends only safe poses."""
    from plantorv.execution.runner import execute_plan
    from plantorv.sim.rig import default_rig
    from plantorv.sim.world import World
    from tests.execution.execfixtures import block, scene_from_world, sort_plan, tray

    stats = {"rigs": 0, "sent": 0, "unsafe": 0, "failed": 0, "crashes": 0}
    with backend_spy() as seen:
        @settings(max_examples=N_RIGS, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow])
        @given(bx=uniform(-0.1, 0.6), by=uniform(-0.45, 0.45), tilt=uniform(-0.3, 0.3),
               shift=st.tuples(uniform(-0.2, 0.2), uniform(-0.2, 0.2), uniform(-0.2, 0.2)))
        def check(bx: float, by: float, tilt: float, shift: tuple[float, float, float]) -> None:
            world = World(name="fuzz")
            try:
                for o in (tray("t_red", "red", 0.30, 0.18), tray("t_blue", "blue", 0.30, -0.18),
                          block("b_red", "red", bx, by), block("b_blue", "blue", 0.35, -0.03)):
                    world.add(o)
            except PlantorvError:
                return  # overlapping or off the table: not a world
            rig = default_rig(scale=0.25)
            assert rig.T_base_camera is not None
            c, s = math.cos(tilt), math.sin(tilt)
            wobble = Transform.from_rt(np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]]), np.array(shift))
            rig = rig.model_copy(update={"T_base_camera": rig.T_base_camera @ wobble})
            try:
                scene = scene_from_world(world, rig)
            except (PlantorvError, ValueError, cv2.error):
                return  # the object is outside this camera's view or overlaps another: nothing to execute
            plan = sort_plan(world)
            plan = plan.model_copy(update={"actions": plan.actions[:1], "orderings": ()})
            before = len(seen)
            stats["rigs"] += 1
            robot = SimRobot(world.copy())
            try:
                report = execute_plan(plan, scene, robot, speed=0.25)
                stats["failed"] += int(not report.success)
            except PlantorvError:
                stats["failed"] += 1
            except Exception:
                stats["crashes"] += 1
                raise
            finally:
                robot.close()
            new = seen[before:]
            stats["sent"] += len(new)
            bad = [p for _, p, _, _ in new if not oracle(p)]
            stats["unsafe"] += len(bad)
            assert not bad, f"unsafe poses reached the sim: {bad[:3]}"

        check()
    # The early returns above (no world, not in view) must not leave the test without cases.
    assert stats["rigs"] >= max(2, N_RIGS // 4), stats
    assert stats["sent"] > 0 and stats["crashes"] == 0, stats
    FIGURES.add("workspace/rigs", cases=stats["rigs"], passed=stats["rigs"] - stats["crashes"],
                unsafe=stats["unsafe"], crashes=stats["crashes"], sent=stats["sent"], failed_runs=stats["failed"])


def test_no_backend_overrides_the_public_validated_methods() -> None:
    import plantorv.execution.mock
    import plantorv.execution.sim_robot
    import plantorv.execution.ur3  # noqa: F401 - every backend class is loaded

    def subclasses(cls: type) -> set[type]:
        out: set[type] = set(cls.__subclasses__())
        for c in list(out):
            out |= subclasses(c)
        return out

    backends = [c for c in subclasses(Robot) if c.__module__.startswith("plantorv.")]
    assert {SimRobot, UR3Robot, MockRobot} <= set(backends)
    for cls in backends:
        for name in ("move_l", "gripper_move", "stop", "motion_done", "setup"):
            assert getattr(cls, name) is getattr(Robot, name), f"{cls.__name__} overrides {name}"
    FIGURES.add("workspace/bypass", cases=len(backends), passed=len(backends))


def test_protected_methods_are_called_only_by_the_safety_layer() -> None:
    """Static check over plantorv/: ``._move_l(`` / ``._gripper_move(`` appear only in Robot's public
    methods or as ``super()`` calls inside a backend's own implementation."""
    root = Path(inspect.getfile(Robot)).parents[1]
    offenders = []
    for path in root.rglob("*.py"):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for fn in ast.walk(tree):
            if not isinstance(fn, ast.FunctionDef | ast.AsyncFunctionDef):
                continue
            for node in ast.walk(fn):
                if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and \
                        node.func.attr in ("_move_l", "_gripper_move"):
                    is_super = isinstance(node.func.value, ast.Call) and getattr(node.func.value.func, "id", "") == "super"
                    public = path.name == "robot.py" and fn.name in ("move_l", "gripper_move")
                    if not (public or (is_super and fn.name == node.func.attr)):
                        offenders.append(f"{path.relative_to(root)}:{node.lineno} in {fn.name}")
    FIGURES.add("workspace/bypass", cases=1, passed=int(not offenders), unsafe=len(offenders))
    assert not offenders, offenders
