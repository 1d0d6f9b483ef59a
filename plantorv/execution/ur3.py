"""A real UR3 through ur_rtde, plus the 2F-85 on port 63352: one driver object owns every connection.

Connection is bounded: a TCP probe with a short timeout first (a closed port or a dead host fails in
milliseconds), then the RTDE constructors under ``signal.setitimer`` in the main thread, because
ur_rtde blocks forever on a port that accepts but never answers and holds the GIL while doing so
(a thread cannot bound it; elsewhere a subprocess probe does). Moves are asynchronous
(``moveL(..., asynchronous=True)``) and polled, so no tick blocks; a fault stops the arm with
``stopL``. The ur_rtde modules can be injected, which is how the mock backend runs this same code.
"""

from __future__ import annotations

import importlib
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from types import ModuleType
from typing import Any, TypeVar

from plantorv.errors import ConfigError, RobotError
from plantorv.execution.gripper import ROBOTIQ_PORT, RobotiqGripper
from plantorv.execution.motion import ROBOTIQ_2F85_TCP_OFFSET_M
from plantorv.execution.poses import TcpPose
from plantorv.execution.robot import GripperState, Robot
from plantorv.execution.safety import SafetyLimits
from plantorv.logs import get_logger
from plantorv.model.transform import Transform

log = get_logger("execution")

RTDE_PORT = 30004
ROBOT_MODE_RUNNING = 7  # UR robot mode "running" (powered, brakes released)
SAFETY_MODES_OK = (1, 2)  # normal, reduced
STOP_DECELERATION_M_S2 = 2.0
START_GRACE_S = 0.5  # how long an asynchronous move may take to show up as running
T = TypeVar("T")


class _Alarm(BaseException):
    """Raised from the SIGALRM handler; BaseException so no library ``except Exception`` swallows it."""


def probe_tcp(host: str, port: int, timeout_s: float) -> None:
    """Fail fast and clearly when nothing listens at ``host:port``."""
    try:
        with socket.create_connection((host, port), timeout=timeout_s):
            pass
    except TimeoutError as exc:
        raise RobotError(f"no answer from {host}:{port} within {timeout_s:.1f} s; check the robot's IP address and network") from exc
    except OSError as exc:
        raise RobotError(f"cannot reach {host}:{port}: {exc.strerror or exc}; check that the robot is on and the address is right") from exc


def bounded(factory: Callable[[], T], timeout_s: float, what: str) -> T:
    """Run a blocking constructor with a hard time limit (SIGALRM; main thread only).

    ur_rtde's blocked read returns EINTR and raises ``RuntimeError: read: Interrupted system call``
    before Python runs the handler; pure-Python code gets the handler's exception instead. Both end
    here as one timeout error, wherever the alarm lands.
    """
    fired = False
    error: BaseException | None = None

    def on_alarm(signum: int, frame: Any) -> None:
        nonlocal fired
        fired = True
        raise _Alarm()

    old = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, timeout_s)
    try:
        try:
            return factory()
        except RuntimeError as exc:
            error = exc
    except _Alarm:
        fired = True
    finally:
        try:
            signal.setitimer(signal.ITIMER_REAL, 0)
        except _Alarm:
            fired = True
        signal.signal(signal.SIGALRM, old)
    if fired or "Interrupted system call" in str(error):
        raise RobotError(
            f"{what} did not answer within {timeout_s:.1f} s (the port accepts connections but RTDE never "
            "responds); check that the controller is booted and no other RTDE client holds it"
        )
    raise RobotError(f"{what} failed: {' '.join(str(error).split())}") from error


def subprocess_probe(host: str, timeout_s: float) -> None:
    """Outside the main thread: prove the RTDE handshake completes in a child process first."""
    code = "import sys, rtde_receive; rtde_receive.RTDEReceiveInterface(sys.argv[1]).disconnect()"
    try:
        proc = subprocess.run([sys.executable, "-c", code, host], capture_output=True, timeout=timeout_s, check=False)
    except subprocess.TimeoutExpired:
        raise RobotError(f"RTDE at {host} did not answer within {timeout_s:.1f} s") from None
    if proc.returncode != 0:
        raise RobotError(f"RTDE at {host} refused the connection: {proc.stderr.decode(errors='replace').strip().splitlines()[-1:]}")


class UR3Robot(Robot):
    name = "ur3"

    def __init__(
        self,
        host: str,
        limits: SafetyLimits | None = None,
        *,
        rtde_port: int = RTDE_PORT,
        gripper_port: int = ROBOTIQ_PORT,
        connect_timeout_s: float = 5.0,
        tcp_offset_m: float = ROBOTIQ_2F85_TCP_OFFSET_M,
        control_module: ModuleType | Any | None = None,
        receive_module: ModuleType | Any | None = None,
        T_world_base: Transform | None = None,  # noqa: N803
    ) -> None:
        super().__init__(limits, T_world_base)
        if not host:
            raise RobotError("ur3 backend needs a host: --robot ur3://192.168.1.10")
        self.host, self.rtde_port, self.gripper_port = host, rtde_port, gripper_port
        self.connect_timeout_s, self.tcp_offset_m = connect_timeout_s, tcp_offset_m
        self._control_module, self._receive_module = control_module, receive_module
        self._injected = control_module is not None
        self._lock = threading.RLock()
        self.ctrl: Any = None
        self.rcv: Any = None
        self.gripper: RobotiqGripper | None = None
        self._progress_before = -1
        self._move_sent = 0.0

    @classmethod
    def from_spec(cls, rest: str, *, world: Any = None, limits: SafetyLimits | None = None) -> UR3Robot:
        """``--robot ur3://HOST``: the robot's address; nothing connects yet."""
        host = rest.strip("/")
        if not host:
            raise ConfigError("give the robot's address: --robot ur3://192.168.1.10", field="--robot")
        return cls(host, limits)

    @classmethod
    def check_available(cls) -> str | None:
        try:
            importlib.import_module("rtde_control")
            importlib.import_module("rtde_receive")
        except ImportError as exc:
            return f"ur_rtde is not installed ({exc}); pip install ur-rtde"
        return None

    # -- connection ---------------------------------------------------------------------------------
    def _construct(self, factory: Callable[[], T], what: str) -> T:
        if threading.current_thread() is threading.main_thread():
            return bounded(factory, self.connect_timeout_s, what)
        if not self._injected:
            subprocess_probe(self.host, self.connect_timeout_s)
        return factory()

    def _connect(self) -> None:
        ctl = self._control_module or importlib.import_module("rtde_control")
        rcv = self._receive_module or importlib.import_module("rtde_receive")
        probe_tcp(self.host, self.rtde_port, min(self.connect_timeout_s, 2.0))
        try:
            with self._lock:
                self.rcv = self._construct(lambda: rcv.RTDEReceiveInterface(self.host), f"RTDE receive at {self.host}")
                self._preflight()
                try:
                    self.ctrl = self._construct(lambda: ctl.RTDEControlInterface(self.host), f"RTDE control at {self.host}")
                except RobotError as exc:
                    if "remote" in str(exc).lower():  # ur_rtde checks Remote Control mode in its constructor
                        raise RobotError(f"{exc}; select Remote Control on the teach pendant (e-Series) and retry") from exc
                    raise
                if not self.ctrl.isProgramRunning():
                    raise RobotError("the rtde_control script is not running on the controller; select Remote Control on the pendant")
                self.ctrl.setTcp([0.0, 0.0, self.tcp_offset_m, 0.0, 0.0, 0.0])
            self.gripper = RobotiqGripper(self.host, self.gripper_port, timeout_s=min(self.connect_timeout_s, 2.0))
            self.gripper.setup()
            self.gripper.activate(timeout_s=self.connect_timeout_s)
        except BaseException:
            self._close()
            raise

    def _preflight(self) -> None:
        mode = int(self.rcv.getRobotMode())
        if mode != ROBOT_MODE_RUNNING:
            raise RobotError(f"robot mode is {mode}, not running ({ROBOT_MODE_RUNNING}); power on and release the brakes on the pendant")
        if self.rcv.isEmergencyStopped():
            raise RobotError("the robot is emergency-stopped; release the e-stop and restart")
        if self.rcv.isProtectiveStopped():
            raise RobotError("the robot is in a protective stop; clear it on the pendant after checking the cell")
        safety = int(self.rcv.getSafetyMode())
        if safety not in SAFETY_MODES_OK:
            raise RobotError(f"safety mode is {safety} (not normal or reduced); resolve it on the pendant")

    def _close(self) -> None:
        with self._lock:
            for what, obj, method in (("gripper", self.gripper, "close"), ("control", self.ctrl, "stopScript"),
                                      ("control", self.ctrl, "disconnect"), ("receive", self.rcv, "disconnect")):
                if obj is None:
                    continue
                try:
                    getattr(obj, method)()
                except Exception as exc:  # noqa: BLE001 - closing must reach every connection
                    log.warning("closing %s: %s failed: %s", what, method, exc)
            self.gripper, self.ctrl, self.rcv = None, None, None

    # -- health -------------------------------------------------------------------------------------
    def _check_health(self) -> None:
        if not (self.ctrl.isConnected() and self.rcv.isConnected()):
            raise RobotError(f"lost the connection to the robot at {self.host} during motion")
        if self.rcv.isProtectiveStopped():
            raise RobotError("protective stop: the robot stopped itself (collision or limit); inspect the cell, clear it on the pendant")
        if self.rcv.isEmergencyStopped():
            raise RobotError("emergency stop pressed")

    # -- motion -------------------------------------------------------------------------------------
    def _move_l(self, pose: TcpPose, speed: float, accel: float) -> None:
        with self._lock:
            self._check_health()
            self._progress_before = int(self.ctrl.getAsyncOperationProgress())
            self._move_sent = time.monotonic()
            if self.ctrl.moveL(pose.ur(), speed, accel, True) is False:
                raise RobotError(f"the controller rejected moveL to {pose}")

    def _motion_done(self) -> bool:
        with self._lock:
            self._check_health()
            # ur_rtde: progress >= 0 while an asynchronous move runs; when one ends the negative value
            # toggles (-1 ↔ -2), so "negative and different from before the move" means this move ended,
            # even one too short to be seen running. Right after moveL the old value can still show.
            progress = int(self.ctrl.getAsyncOperationProgress())
            if progress >= 0:
                return False
            if progress != self._progress_before:
                return True
            # Not started yet, or a controller that does not toggle: trust a steady arm after a grace time.
            return time.monotonic() - self._move_sent > START_GRACE_S and bool(self.ctrl.isSteady())

    def _stop(self) -> None:
        with self._lock:
            if self.ctrl is None:
                return
            try:
                self.ctrl.stopL(STOP_DECELERATION_M_S2)
            except Exception as exc:  # noqa: BLE001 - reported, the caller's error stays the cause
                raise RobotError(f"stopL failed: {exc}") from exc

    def _tcp_pose(self) -> TcpPose:
        with self._lock:
            values = list(self.rcv.getActualTCPPose())
        return TcpPose(T_base_tcp_ur=tuple(float(v) for v in values))  # type: ignore[arg-type]

    def _joint_positions(self) -> tuple[float, ...] | None:
        with self._lock:
            values = list(self.rcv.getActualQ())
        return tuple(float(v) for v in values) if len(values) == 6 else None

    # -- gripper ------------------------------------------------------------------------------------
    def _gripper_move(self, width_m: float, speed: float, force: float) -> None:
        assert self.gripper is not None
        self.gripper.move(width_m, speed, force)

    def _gripper_state(self) -> GripperState:
        assert self.gripper is not None
        return self.gripper.state()
