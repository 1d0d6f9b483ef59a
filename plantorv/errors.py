"""One exception root, one subclass per layer.

Every message is meant to be shown to a user as a single line: it names the thing that is wrong and,
where possible, what to do about it. The CLI turns any :class:`PlantorvError` into that line and exit
code 2; anything else is a bug.
"""

from __future__ import annotations

from pathlib import Path


class PlantorvError(Exception):
    """Root of every error plantorv raises on purpose."""

    exit_code = 2

    def one_line(self) -> str:
        """The message folded onto one line, for the CLI."""
        return " ".join(str(self).split())


class InputError(PlantorvError):
    """A file or value given by the user is missing, unreadable or malformed.

    ``source`` names the file (or the option), ``field`` the part of it that is wrong.
    """

    def __init__(self, message: str, *, source: str | Path | None = None, field: str | None = None) -> None:
        self.source = str(source) if source is not None else None
        self.field = field
        where = ""
        if self.source is not None:
            where = f"{self.source}"
            if field:
                where += f": {field}"
            where += ": "
        elif field:
            where = f"{field}: "
        super().__init__(f"{where}{message}")


class RigError(InputError):
    """A camera rig (intrinsics, extrinsics, rig file) is invalid."""


class SceneFileError(InputError):
    """A scene JSON file is missing or does not follow the scene schema."""


class ConfigError(InputError):
    """A configuration file or option is invalid."""


class BackendUnavailableError(PlantorvError):
    """A registered backend cannot be loaded (missing package, file, endpoint)."""


class UnknownBackendError(PlantorvError):
    """A backend name is not in the registry."""


class SimError(PlantorvError):
    """The synthetic world was asked for something impossible (overlapping objects, unknown demo...)."""


class PerceptionError(PlantorvError):
    """Perception could not turn a frame into a scene."""


class EndpointError(PerceptionError):
    """An HTTP backend (VLM, segmentation server) could not be reached or refused the request."""


class KnowledgeError(PlantorvError):
    """Facts or goals could not be derived from a scene and an instruction."""


class GoalError(KnowledgeError):
    """An instruction cannot be turned into a goal over the objects of the scene."""


class UnreadableInstructionError(GoalError):
    """The grammar cannot read the sentence's form (the LLM parser may, when one is configured)."""


class UnknownWordError(UnreadableInstructionError):
    """The instruction uses a word neither the grammar nor the scene knows."""


class AbsentObjectError(GoalError):
    """The instruction refers to something the scene does not contain."""


class AmbiguousReferenceError(GoalError):
    """A noun phrase matches several objects where the instruction needs one."""


class ContradictoryGoalError(GoalError):
    """The goal atoms cannot all hold at once (object in two trays, stack cycle...)."""


class LLMAnswerError(GoalError):
    """The LLM goal parser's answer could not be parsed or validated, even after repairs."""


class PlanningError(PlantorvError):
    """No valid plan: unsolvable, timed out, engine missing or plan invalid."""


class ExecutionError(PlantorvError):
    """A plan could not be executed to the end."""


class RobotError(ExecutionError):
    """A robot or gripper reported a fault or could not be reached."""


class RobotNotConnectedError(RobotError):
    """A robot command was issued before ``setup()``."""


class SafetyError(ExecutionError):
    """A motion target violates the workspace, reach or speed limits; nothing was sent."""


class EvaluationError(PlantorvError):
    """An evaluation run cannot score anything (no frame usable, no reference, no run to tabulate)."""


class ReferenceFileError(InputError):
    """A reference annotation (ArUco or ground-truth JSON, marker map) is missing or malformed."""
