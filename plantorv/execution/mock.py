"""The mock robot: :class:`UR3Robot`'s own code against fake ur_rtde modules and a fake 2F-85 server.

The fakes have ur_rtde 1.6.5's class and method names and record every call; the gripper server is a
real TCP server on 127.0.0.1 speaking the port-63352 protocol. Faults are scripted: refused connection,
silent RTDE port, connection dropped mid-move, protective stop, missed grasp, gripper fault code.
Time is simulated: :meth:`MockRobot.advance` moves the fake controller's clock.
"""

from __future__ import annotations

import socket
import socketserver
import threading
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Any

import numpy as np

from plantorv.errors import ConfigError
from plantorv.execution import kinematics
from plantorv.execution.gripper import width_to_pos
from plantorv.execution.kinematics import UR3_HOME_Q
from plantorv.execution.motion import ROBOTIQ_2F85_TCP_OFFSET_M, MotionConfig
from plantorv.execution.poses import rotvec_to_matrix
from plantorv.execution.primitives import home_pose
from plantorv.execution.safety import SafetyLimits
from plantorv.execution.ur3 import UR3Robot

FAULTS = ("refused", "silent", "drop", "protective_stop", "missed_grasp", "gripper_fault")


@dataclass
class MockFaults:
    refused: bool = False  # nothing listens on the RTDE port
    silent: bool = False  # the RTDE port accepts and never answers
    drop_at_move: int | None = None  # the connection drops during this (1-based) moveL
    protective_stop_at_move: int | None = None
    missed_grasp: bool = False  # every close reaches its destination with no object
    gripper_fault: int | None = None  # FLT code the gripper reports after its first GTO

    @classmethod
    def parse(cls, name: str | None) -> MockFaults:
        if not name:
            return cls()
        if name not in FAULTS:
            raise ConfigError(f"unknown mock fault {name!r}; choose one of {', '.join(FAULTS)}", field="--robot")
        return {
            "refused": cls(refused=True),
            "silent": cls(silent=True),
            "drop": cls(drop_at_move=3),
            "protective_stop": cls(protective_stop_at_move=3),
            "missed_grasp": cls(missed_grasp=True),
            "gripper_fault": cls(gripper_fault=0x0B),
        }[name]


@dataclass
class FakeController:
    """The simulated controller behind the fake RTDE interfaces (shared by control and receive)."""

    faults: MockFaults
    silent_address: tuple[str, int] | None = None
    now: float = 0.0
    tcp: np.ndarray = field(default_factory=lambda: np.array(home_pose(MotionConfig()).ur()))
    _q: np.ndarray = field(default_factory=lambda: np.array(UR3_HOME_Q))
    calls: list[tuple[str, tuple[Any, ...]]] = field(default_factory=list)
    moves: int = 0
    connected: bool = True
    protective_stop: bool = False
    progress_idle: int = -1  # ur_rtde toggles -1 / -2 each time an asynchronous operation ends
    start_latency_polls: int = 1  # polls during which a just-sent move does not show as running yet
    _motion: tuple[np.ndarray, np.ndarray, float, float] | None = None
    _latency: int = 0

    def record(self, name: str, *args: Any) -> None:
        self.calls.append((name, args))

    def handshake(self) -> None:
        if self.faults.silent and self.silent_address is not None:
            # Like ur_rtde: connect, then wait for an RTDE answer that never comes.
            with socket.create_connection(self.silent_address) as s:
                s.recv(1)

    def update(self) -> None:
        if self._motion is None:
            return
        p0, p1, t0, t1 = self._motion
        s = min(1.0, (self.now - t0) / max(t1 - t0, 1e-9))
        self.tcp = p0 + s * (p1 - p0)
        n = self.moves
        if s >= 0.5 and n == self.faults.drop_at_move:
            self.connected, self._motion = False, None
        elif s >= 0.5 and n == self.faults.protective_stop_at_move:
            self.protective_stop, self._motion = True, None
        elif s >= 1.0:
            self._end_motion()

    def joints(self) -> np.ndarray:
        """Joint angles for the current tool pose (the mock moves the tool; its joints follow by IK, seeded
        from the last solution, as the real arm's would for a small move)."""
        t = np.eye(4)
        t[:3, :3] = rotvec_to_matrix(self.tcp[3:6])
        t[:3, 3] = self.tcp[:3]
        tool = np.eye(4)
        tool[2, 3] = ROBOTIQ_2F85_TCP_OFFSET_M
        q = kinematics.inverse(t, self._q, tool)
        if q is not None:
            self._q = q
        return self._q

    def _end_motion(self) -> None:
        self._motion = None
        self.progress_idle = -2 if self.progress_idle == -1 else -1

    def progress(self) -> int:
        running = self.running()
        if self._latency > 0:
            self._latency -= 1  # the controller has not picked the move up yet: the old idle value
            return self.progress_idle
        return 0 if running else self.progress_idle

    def start_move(self, pose: list[float], speed: float) -> None:
        self.moves += 1
        p1 = np.array(pose, dtype=float)
        dist = float(np.linalg.norm(p1[:3] - self.tcp[:3]))
        self._motion = (self.tcp.copy(), p1, self.now, self.now + max(dist / speed, 0.01))
        self._latency = self.start_latency_polls

    def running(self) -> bool:
        self.update()
        return self._motion is not None

    def stop(self) -> None:
        self.update()
        if self._motion is not None:
            self._end_motion()


def fake_rtde_modules(ctl: FakeController) -> tuple[Any, Any]:
    """(rtde_control, rtde_receive) stand-ins with ur_rtde's names, bound to ``ctl``."""

    class RTDEControlInterface:
        def __init__(self, hostname: str, frequency: float = -1.0, flags: int = 0, ur_cap_port: int = 50002, rt_priority: int = 0) -> None:
            ctl.record("RTDEControlInterface", hostname)
            ctl.handshake()

        def isProgramRunning(self) -> bool:  # noqa: N802 - ur_rtde's names
            ctl.record("isProgramRunning")
            return True

        def setTcp(self, pose: list[float]) -> bool:  # noqa: N802
            ctl.record("setTcp", tuple(pose))
            return True

        def moveL(self, pose: list[float], speed: float = 0.25, acceleration: float = 1.2, asynchronous: bool = False) -> bool:  # noqa: N802
            ctl.record("moveL", tuple(round(v, 5) for v in pose), speed, acceleration, asynchronous)
            if not ctl.connected or ctl.protective_stop:
                return False
            ctl.start_move(pose, speed)
            return True

        def getAsyncOperationProgress(self) -> int:  # noqa: N802
            ctl.record("getAsyncOperationProgress")
            return ctl.progress()

        def isSteady(self) -> bool:  # noqa: N802
            return not ctl.running()

        def stopL(self, a: float = 10.0) -> None:  # noqa: N802
            ctl.record("stopL", a)
            ctl.stop()

        def isConnected(self) -> bool:  # noqa: N802
            ctl.update()
            return ctl.connected

        def stopScript(self) -> None:  # noqa: N802
            ctl.record("stopScript")

        def disconnect(self) -> None:
            ctl.record("disconnect")

    class RTDEReceiveInterface:
        def __init__(self, hostname: str, frequency: float = -1.0, variables: list[str] | None = None, verbose: bool = False,
                     use_upper_range_registers: bool = False, rt_priority: int = 0) -> None:
            ctl.record("RTDEReceiveInterface", hostname)
            ctl.handshake()

        def getActualTCPPose(self) -> list[float]:  # noqa: N802
            ctl.update()
            return [float(v) for v in ctl.tcp]

        def getActualQ(self) -> list[float]:  # noqa: N802
            ctl.update()
            return [float(v) for v in ctl.joints()]

        def getRobotMode(self) -> int:  # noqa: N802
            return 7

        def getSafetyMode(self) -> int:  # noqa: N802
            return 3 if ctl.protective_stop else 1

        def isProtectiveStopped(self) -> bool:  # noqa: N802
            ctl.update()
            return ctl.protective_stop

        def isEmergencyStopped(self) -> bool:  # noqa: N802
            return False

        def isConnected(self) -> bool:  # noqa: N802
            ctl.update()
            return ctl.connected

        def disconnect(self) -> None:
            ctl.record("receive.disconnect")

    return SimpleNamespace(RTDEControlInterface=RTDEControlInterface), SimpleNamespace(RTDEReceiveInterface=RTDEReceiveInterface)


class FakeGripperServer:
    """A 2F-85 behind the Robotiq URCap socket, on 127.0.0.1; ``log`` holds every line received."""

    def __init__(self, ctl: FakeController, speed_m_s: float = 0.15) -> None:
        self.ctl, self.speed = ctl, speed_m_s
        self.log: list[str] = []
        self.vars = {"ACT": 0, "STA": 0, "POS": 0, "PRE": 0, "OBJ": 3, "FLT": 0, "GTO": 0, "SPE": 0, "FOR": 0}
        self._lock = threading.Lock()
        self._motion: tuple[int, int, float, float] | None = None
        self._gtos = 0
        server = self

        class Handler(socketserver.StreamRequestHandler):
            def handle(self) -> None:
                for raw in self.rfile:
                    line = raw.decode("ascii", errors="replace").strip()
                    if line:
                        self.wfile.write((server.answer(line) + "\n").encode("ascii"))

        self._server = socketserver.ThreadingTCPServer(("127.0.0.1", 0), Handler)
        self._server.daemon_threads = True
        self.port = int(self._server.server_address[1])
        self._thread = threading.Thread(target=self._server.serve_forever, kwargs={"poll_interval": 0.05}, name="fake-2f85", daemon=True)

    def start(self) -> FakeGripperServer:
        self._thread.start()
        return self

    def stop(self) -> None:
        self._server.shutdown()
        self._server.server_close()

    def _update(self) -> None:
        if self._motion is None:
            return
        p0, p1, t0, t1 = self._motion
        s = min(1.0, (self.ctl.now - t0) / max(t1 - t0, 1e-9))
        if s < 1.0:
            self.vars["POS"], self.vars["OBJ"] = int(round(p0 + s * (p1 - p0))), 0
            return
        self._motion = None
        closing = p1 > p0
        if closing and not self.ctl.faults.missed_grasp:
            self.vars["POS"], self.vars["OBJ"] = min(p1, width_to_pos(0.04)), 2  # stopped on a 40 mm object
        else:
            self.vars["POS"], self.vars["OBJ"] = p1, 3

    def answer(self, line: str) -> str:
        with self._lock:
            self.log.append(line)
            parts = line.split()
            self._update()
            if parts[0] == "GET" and len(parts) == 2 and parts[1] in self.vars:
                if parts[1] == "STA" and self.vars["ACT"] == 1:
                    self.vars["STA"] = 3
                return f"{parts[1]} {self.vars[parts[1]]}"
            if parts[0] == "SET" and len(parts) >= 3 and len(parts) % 2 == 1:
                pairs = dict(zip(parts[1::2], (int(v) for v in parts[2::2]), strict=True))
                self.vars.update({k: v for k, v in pairs.items() if k not in ("POS",)})
                if "POS" in pairs:
                    self.vars["PRE"] = pairs["POS"]
                if pairs.get("GTO") == 1:
                    self._gtos += 1
                    if self.ctl.faults.gripper_fault is not None:
                        self.vars["FLT"] = self.ctl.faults.gripper_fault
                    else:
                        p0, p1 = self.vars["POS"], self.vars["PRE"]
                        dt = abs(p1 - p0) / 255 * 0.085 / self.speed
                        self._motion = (p0, p1, self.ctl.now, self.ctl.now + dt)
                        self.vars["OBJ"] = 0
                return "ack"
            return "?"


class _SilentListener:
    """Accepts TCP connections on 127.0.0.1 and never says a word (a hung RTDE server)."""

    def __init__(self) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(8)
        self.port = int(self.sock.getsockname()[1])

    def close(self) -> None:
        self.sock.close()


def _closed_port() -> int:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = int(s.getsockname()[1])
    s.close()
    return port


class MockRobot(UR3Robot):
    """``--robot mock[:FAULT]``: the ur3 driver against the fakes above, on a simulated clock."""

    name = "mock"
    simulated = True

    def __init__(self, faults: MockFaults | str | None = None, limits: SafetyLimits | None = None, connect_timeout_s: float = 1.0) -> None:
        self.faults = faults if isinstance(faults, MockFaults) else MockFaults.parse(faults)
        self.controller = FakeController(self.faults)
        control, receive = fake_rtde_modules(self.controller)
        super().__init__("127.0.0.1", limits, connect_timeout_s=connect_timeout_s, control_module=control, receive_module=receive)
        self.server: FakeGripperServer | None = None
        self.gripper_log: list[str] = []  # every line the fake gripper received (kept after close)
        self._listener: _SilentListener | None = None

    @classmethod
    def from_spec(cls, rest: str, *, world: Any = None, limits: SafetyLimits | None = None) -> MockRobot:
        """``--robot mock[:FAULT]``: the fault script after the colon."""
        return cls(rest or None, limits)

    @classmethod
    def check_available(cls) -> str | None:
        return None

    def _connect(self) -> None:
        self._listener = _SilentListener()
        self.controller.silent_address = ("127.0.0.1", self._listener.port)
        self.rtde_port = _closed_port() if self.faults.refused else self._listener.port
        self.server = FakeGripperServer(self.controller).start()
        self.gripper_log = self.server.log
        self.gripper_port = self.server.port
        try:
            super()._connect()
        except BaseException:
            self._shutdown_servers()
            raise

    def _close(self) -> None:
        try:
            super()._close()
        finally:
            self._shutdown_servers()

    def _shutdown_servers(self) -> None:
        if self.server is not None:
            self.server.stop()
            self.server = None
        if self._listener is not None:
            self._listener.close()
            self._listener = None

    def clock(self) -> float:
        return self.controller.now

    def advance(self, dt: float) -> None:
        self.controller.now += max(0.0, dt)
