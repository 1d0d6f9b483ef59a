"""Robotiq 2F-85 through the Robotiq Grippers URCap's ASCII protocol on TCP port 63352.

``SET <VAR> <value> ...`` is answered with ``ack``, ``GET <VAR>`` with ``<VAR> <value>``. Positions are
0 (open, 85 mm) … 255 (closed). ``OBJ`` reports object detection: a close that stops on contact (2)
is a grasp; one that reaches its destination (3) closed on nothing. ur_rtde 1.6.5 ships no Python
binding for its C++ RobotiqGripper, hence this client.
"""

from __future__ import annotations

import socket
import threading
import time

from plantorv.errors import RobotError
from plantorv.execution.robot import GRIPPER_MAX_WIDTH_M, GripperState

ROBOTIQ_PORT = 63352
STA_ACTIVE = 3
OBJ_MOVING, OBJ_OUTER_GRIP, OBJ_INNER_GRIP, OBJ_AT_DEST = 0, 1, 2, 3


def fault_text(code: int) -> str | None:
    """Robotiq gFLT codes as a sentence, None for no fault."""
    if code == 0:
        return None
    if code in (0x05, 0x07):
        return f"fault 0x{code:02X}: activation needed"
    if code == 0x08:
        return f"fault 0x{code:02X}: overheating; let the gripper cool down"
    if code == 0x09:
        return f"fault 0x{code:02X}: no communication for 1 s"
    if 0x0A <= code <= 0x0F:
        return f"major fault 0x{code:02X}: reset the gripper (power cycle) before continuing"
    return f"fault 0x{code:02X}"


def width_to_pos(width_m: float) -> int:
    return int(round(min(max(1.0 - width_m / GRIPPER_MAX_WIDTH_M, 0.0), 1.0) * 255))


def pos_to_width(pos: int) -> float:
    return (1.0 - min(max(pos, 0), 255) / 255.0) * GRIPPER_MAX_WIDTH_M


class RobotiqGripper:
    """One socket, one lock; every call is a short request/answer bounded by the socket timeout."""

    def __init__(self, host: str, port: int = ROBOTIQ_PORT, timeout_s: float = 2.0) -> None:
        self.host, self.port, self.timeout_s = host, port, timeout_s
        self._sock: socket.socket | None = None
        self._buf = b""
        self._lock = threading.Lock()
        self._requested: int | None = None

    def setup(self) -> None:
        try:
            self._sock = socket.create_connection((self.host, self.port), timeout=self.timeout_s)
        except OSError as exc:
            raise RobotError(
                f"cannot reach the Robotiq gripper at {self.host}:{self.port}: {exc.strerror or exc}; "
                "is the Robotiq Grippers URCap installed and running?"
            ) from exc

    def close(self) -> None:
        if self._sock is not None:
            try:
                self._sock.close()
            finally:
                self._sock = None

    def _request(self, line: str) -> str:
        if self._sock is None:
            raise RobotError("gripper not connected")
        with self._lock:
            try:
                self._sock.sendall(line.encode("ascii") + b"\n")
                while b"\n" not in self._buf:
                    chunk = self._sock.recv(1024)
                    if not chunk:
                        raise RobotError(f"gripper at {self.host}:{self.port} closed the connection")
                    self._buf += chunk
            except TimeoutError as exc:
                raise RobotError(f"gripper at {self.host}:{self.port} did not answer {line.split()[0]} within {self.timeout_s:.1f} s") from exc
            except OSError as exc:
                raise RobotError(f"gripper connection failed: {exc.strerror or exc}") from exc
            answer, self._buf = self._buf.split(b"\n", 1)
        return answer.decode("ascii", errors="replace").strip()

    def set(self, **values: int) -> None:
        line = "SET " + " ".join(f"{k} {int(v)}" for k, v in values.items())
        answer = self._request(line)
        if answer != "ack":
            raise RobotError(f"gripper refused {line!r}: answered {answer!r}")

    def get(self, var: str) -> int:
        answer = self._request(f"GET {var}")
        parts = answer.split()
        if len(parts) != 2 or parts[0] != var:
            raise RobotError(f"gripper answered {answer!r} to GET {var}")
        try:
            return int(parts[1])
        except ValueError as exc:
            raise RobotError(f"gripper answered {answer!r} to GET {var}") from exc

    def activate(self, timeout_s: float = 5.0) -> None:
        """Reset and activate unless already active (blocking: call from ``setup``, not a tick)."""
        if self.get("STA") == STA_ACTIVE:
            return
        self.set(ACT=0)
        self.set(ACT=1)
        deadline = time.monotonic() + timeout_s
        while self.get("STA") != STA_ACTIVE:
            fault = fault_text(self.get("FLT"))
            if fault and "activation" not in fault:
                raise RobotError(f"gripper activation failed: {fault}")
            if time.monotonic() > deadline:
                raise RobotError(f"gripper did not activate within {timeout_s:.0f} s")
            time.sleep(0.01)

    def move(self, width_m: float, speed: float, force: float) -> None:
        self._requested = width_to_pos(width_m)
        # GTO last: the gripper starts moving once the target, speed and force are set.
        self.set(POS=self._requested, SPE=int(round(speed * 255)), FOR=int(round(force * 255)), GTO=1)

    def state(self) -> GripperState:
        fault = fault_text(self.get("FLT"))
        pos = self.get("POS")
        if fault:
            return GripperState(moving=False, object_detected=False, width_m=pos_to_width(pos), fault=fault)
        # Until the request is echoed, OBJ still describes the previous motion.
        if self._requested is not None and self.get("PRE") != self._requested:
            return GripperState(moving=True, object_detected=False, width_m=pos_to_width(pos))
        obj = self.get("OBJ")
        return GripperState(
            moving=obj == OBJ_MOVING,
            object_detected=obj in (OBJ_OUTER_GRIP, OBJ_INNER_GRIP),
            width_m=pos_to_width(pos),
        )
