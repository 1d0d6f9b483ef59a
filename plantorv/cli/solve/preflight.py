"""Everything ``solve`` can check before the first photo: option values, backend names, the robot
address, the sentence's grammar and what the rig must hold for the chosen robot. A mistake there is
refused in well under a second, not after perception and planning (issue #15)."""

from __future__ import annotations

from typing import Any

from plantorv.errors import BackendUnavailableError, ConfigError, InputError


def preflight(opts: Any, source: Any) -> None:
    """Raise the one-line error the first wrong option deserves; construct (never connect) the robot."""
    from plantorv import registry
    from plantorv.execution.inputs import make_robot
    from plantorv.knowledge.goals import precheck_instruction
    from plantorv.perception.grounding import DEPTH_METHODS
    from plantorv.planning.backends import check_planner
    from plantorv.planning.domains import DOMAINS

    precheck_instruction(opts.instruction, parser=opts.parser, options=opts.parser_options)
    for kind, name, flag in (("segmenter", opts.segmenter, "--segmenter"), ("annotator", opts.annotator, "--annotator"),
                             ("depth", opts.depth_source, "--depth-source")):
        if name not in registry.names(kind):
            raise ConfigError(f"unknown {kind} {name!r}; choose one of: {', '.join(registry.names(kind))}", field=flag)
        spec = registry.get_spec(kind, name)
        check = getattr(registry.load(kind, name), "check_available", None)
        if check is not None and registry.takes_options(check):  # checks that see --model-dir, --endpoint
            why = registry.availability(spec, opts.backend_options)
            if why is not None:
                raise BackendUnavailableError(f"{kind} {name!r} cannot run: {why}")
    if opts.parser != "grammar" and opts.parser not in registry.names("goal-parser"):
        raise ConfigError(f"unknown instruction parser {opts.parser!r}; choose one of: "
                          f"{', '.join(registry.names('goal-parser'))}", field="knowledge.parser")
    if opts.parser != "grammar":
        why = registry.availability(registry.get_spec("goal-parser", opts.parser), opts.parser_options or {})
        if why is not None:
            raise BackendUnavailableError(f"instruction parser {opts.parser!r} cannot run: {why}")
    if opts.depth_method not in DEPTH_METHODS:
        raise ConfigError(f"unknown depth method {opts.depth_method!r}; choose one of: {', '.join(DEPTH_METHODS)}",
                          field="--depth-method")
    if opts.domain != "auto" and opts.domain not in DOMAINS:
        raise ConfigError(f"unknown domain {opts.domain!r}; choose auto or one of: {', '.join(DOMAINS)}",
                          field="--domain")
    make_robot(opts.robot, limits=opts.limits)  # unknown kind or no address: named now; nothing connects
    real_robot = not opts.robot.startswith("sim")
    if not real_robot and source.world is None:
        raise InputError("--robot sim acts on a simulator world, and a real photo (--rgb/--depth or a recorded "
                         "dataset) has none; use --robot mock or ur3://HOST, or a --demo scene", field="--robot")
    if real_robot and source.rig.T_base_camera is None:
        raise InputError(f"--robot {opts.robot} needs the camera's pose in the robot base (T_base_camera) in the "
                         "rig, and it has none; run `plantorv calibrate` first", field="--rig")
    # last: it imports the engines (a few seconds), which planning would do anyway
    check_planner(opts.planner)  # unknown, not installed or failing to import: named now
