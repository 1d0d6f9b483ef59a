"""The closed loop of ``plantorv solve``: perceive → facts → goal → PDDL → plan → tree → execute → verify,
and replanning from the re-perceived state when an action fails or a goal atom does not hold.

Safety rules enforced here, before any robot command: every earlier step must have succeeded; an object
the plan moves must be graspable with confident depth; a real robot moves only with ``execute=True``.
Every attempt is recorded in the run folder (see :mod:`plantorv.cli.solve.runfolder`).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from plantorv.cli.access import knowledge_of
from plantorv.cli.solve.runfolder import RunFolder
from plantorv.cli.solve.sources import Capture, FrameSource
from plantorv.errors import ExecutionError, GoalError, PerceptionError, PlantorvError
from plantorv.knowledge.verification import verify_by_class
from plantorv.logs import get_logger
from plantorv.model.scene import Scene

log = get_logger("cli")


@dataclass
class SolveOptions:
    instruction: str
    segmenter: str = "geometric"
    annotator: str = "heuristic"
    depth_source: str = "sensor"
    depth_method: str = "mask-median"
    backend_options: Any = None  # BackendOptions
    parser: str = "grammar"
    parser_options: dict[str, Any] | None = None
    planner: str = "auto"
    timeout_s: float = 60.0
    domain: str = "auto"
    arms: int | None = None
    robot: str = "sim"
    execute: bool = False  # real robots only move with this
    joints: tuple[float, ...] | None = None  # the arm's joint angles, for perception's keep-out (the robot's once it ran)
    confirm: Callable[[str], bool] | None = None  # asked before a real robot moves; None = no terminal
    speed: float = 0.1
    accel: float = 0.5
    limits: Any = None  # SafetyLimits
    max_replans: int = 2
    slip_grasps: int = 0  # sim fault injection: this many grasps slip (the object is pushed aside)
    min_depth_confidence: float = 0.3


@dataclass
class SolveResult:
    outcome: str  # verified | unverified | failed | dry-run
    attempts: int
    verified: dict[str, bool] = field(default_factory=dict)
    reason: str | None = None
    replans: int = 0

    @property
    def ok(self) -> bool:
        return self.outcome in ("verified", "dry-run", "unverified")


Progress = Callable[[str, str, bool], None]  # (step, message, ok)


def _quiet(step: str, message: str, ok: bool = True) -> None:
    log.info("%s: %s%s", step, "" if ok else "FAILED ", message)


def perceive_capture(cap: Capture, opts: SolveOptions) -> Scene:
    from plantorv.perception.keepout import KeepOut
    from plantorv.perception.pipeline import perceive

    return perceive(
        cap.frame, segmenter=opts.segmenter, annotator=opts.annotator, depth_source=opts.depth_source,
        depth_method=opts.depth_method, labels=cap.labels, options=opts.backend_options, source=cap.source,
        keepout=KeepOut(joints_rad=opts.joints) if opts.joints is not None else None,
    )


def _write_scene(run: RunFolder, scene: Scene, cap: Capture) -> None:
    from plantorv.io.scenefile import scene_to_json
    from plantorv.perception.overlay import draw_overlay

    run.write_text("scene.json", scene_to_json(scene) + "\n")
    import cv2

    ok, buf = cv2.imencode(".png", cv2.cvtColor(draw_overlay(cap.frame.rgb, scene), cv2.COLOR_RGB2BGR))
    if ok:
        run.write_bytes("overlay.png", buf.tobytes())


def _goal_text(goal: Any) -> str:
    lines = [f"% goal for: {goal.instruction}", f"% parser: {goal.parser}"]
    lines += [f"% resolved: {k} -> {v}" for k, v in goal.resolved.items()]
    lines += [f"% note: {n}" for n in goal.notes]
    lines += [f"goal({a})." for a in goal.atoms]
    return "\n".join(lines) + "\n"


def _check_uncertain(plan: Any, opts: SolveOptions) -> None:
    """Refuse, before any motion, to grasp an object whose depth or graspability is in doubt."""
    moved = {s.object for a in plan.actions for s in a.steps if s.kind == "pick"}
    for sym in sorted(moved):
        try:
            o = plan.state.object(sym)
        except KeyError:
            continue
        if not o.depth_confident:
            raise ExecutionError(f"refusing to grasp {sym} ({o.tag or o.type}): its depth is not confident "
                                 "(too few valid or too spread depth pixels); re-take the photo or move the camera")
        if not o.graspable:
            raise ExecutionError(f"refusing to grasp {sym} ({o.tag or o.type}): it is not graspable "
                                 "(too large for the 2F-85, out of reach or uncertain)")


def _check_poses(plan: Any, scene: Scene) -> None:
    """Refuse, before any motion, a plan with a pose the UR3 cannot take (a tower's last place too high,
    a pick beyond the workspace): every waypoint of every action, previewed as execution will build them,
    through the safety limits and the arm's inverse kinematics."""
    from plantorv.execution.runner import check_reachable, dry_run

    try:
        previewed = dry_run(plan, scene)
    except ExecutionError as exc:
        # A place with no free spot or a grasp with no clear yaw later in the plan: execution stops there
        # before that motion, and a replan from the photo taken then may find another way.
        log.info("preview stops at %s; execution will stop there and replan", exc.one_line())
        return
    for action, prims in previewed:
        problems = check_reachable(prims)
        if problems:
            raise ExecutionError(f"goal unreachable for the arm: action a{action.index} {action.label()}: "
                                 f"{problems[0]}; nothing was sent (a lower stack or a nearer target may do)")


def _robots(plan: Any, opts: SolveOptions, world: Any) -> dict[str, Any]:
    from plantorv.execution.arms import plan_arms, sim_robots
    from plantorv.execution.inputs import make_robot

    if opts.robot == "sim":
        if world is None:
            raise ExecutionError("--robot sim needs a simulator scene (no --rgb/--depth photos of a real table); "
                                 "use --robot mock or ur3://HOST, or a rendered dataset")
        bots = sim_robots(plan, world, opts.limits)
        first = next(iter(bots.values()))
        first.slip_grasps = opts.slip_grasps  # type: ignore[attr-defined]
        return bots
    return {plan_arms(plan)[0]: make_robot(opts.robot, limits=opts.limits)}


def _verify_text(goal: Any, holds: dict[Any, bool], scene_source: str, lost: list[str] | None = None,
                 warnings: list[str] | None = None) -> str:
    return json.dumps({
        "instruction": goal.instruction,
        "checked_against": scene_source,
        "all_hold": bool(holds) and all(holds.values()) and not lost,
        "atoms": {str(a): ok for a, ok in holds.items()},
        "lost": lost or [],
        "warnings": warnings or [],
    }, indent=2) + "\n"


def run_solve(opts: SolveOptions, run: RunFolder, source: FrameSource, progress: Progress = _quiet) -> SolveResult:
    """Run attempts until the goal is verified, the replanning budget is spent, or a step fails."""
    from plantorv.knowledge.goals import parse_instruction, verify

    why = "initial"
    first_goal: Any = None  # the task as understood from the first photo; verification checks it
    first_state: Any = None
    cap: Capture | None = None
    scene: Scene | None = None
    replans = 0
    while True:
        run.new_attempt(why)
        # -- perceive ---------------------------------------------------------------------------------
        with run.step("perceive") as st:
            if scene is None:  # the verification scene of the last attempt is this attempt's input
                cap = source.capture(run)
                if cap is None:
                    raise PerceptionError("no frame to perceive; give --rgb/--depth/--rig or --scene-dir")
                scene = perceive_capture(cap, opts)
            assert cap is not None
            _write_scene(run, scene, cap)
            st.detail = f"{len(scene.objects)} objects"
        progress("perceive", f"{len(scene.objects)} objects: " + ", ".join(o.tag for o in scene.objects), True)
        # -- facts ------------------------------------------------------------------------------------
        with run.step("facts"):
            kb = knowledge_of(scene)
            run.write_text("facts.lp", kb.text())
        progress("facts", f"{len(kb.state.objects)} symbols, {len(kb.state.atoms)} atoms", True)
        # -- goal -------------------------------------------------------------------------------------
        with run.step("goal"):
            try:
                goal = parse_instruction(opts.instruction, kb.state, parser=opts.parser, options=opts.parser_options)
            except GoalError as exc:
                if first_goal is None:
                    raise
                goal = _carried(first_goal, first_state, kb.state, exc)
            from plantorv.knowledge.capacity import make_room

            asked = goal
            # A tray that cannot hold what goes in: refused now; what must leave a tray first joins the goal.
            plan_state, goal = make_room(scene, kb.state, asked)
            run.write_text("goal.lp", _goal_text(goal))
        if first_goal is None:  # what was asked, not the means: verification never requires a set-aside
            first_goal, first_state = asked, kb.state
        progress("goal", " ".join(str(a) for a in goal.atoms), True)
        now: dict[str, bool] = {str(a): v for a, v in verify(goal, kb.state).items()}
        lost: list[str] = []
        if asked is not first_goal:
            by_class, lost = verify_by_class(first_goal.atoms, first_state, kb.state)
            now.update(by_class)
        if all(now.values()) and not lost:
            run.write_text("verify.json", _verify_text(goal, now, scene.provenance.source))
            run.end_attempt("verified", actions=0)
            return SolveResult("verified", run.attempt, now, None, replans)
        # -- PDDL + plan ------------------------------------------------------------------------------
        from plantorv.planning.backends import make_planner
        from plantorv.planning.solve import prepare, write_pddl

        with run.step("pddl"):
            _task, dom, problem = prepare(plan_state, goal, opts.domain, opts.arms)
            write_pddl(problem, dom, run.attempt_dir)
        with run.step("plan") as st:
            plan = make_planner(opts.planner, timeout_s=opts.timeout_s, domain=opts.domain,
                                arms=opts.arms).plan(plan_state, goal, scene_file=str(run.path("scene.json")))
            from plantorv.planning import render

            run.write_text("plan.json", plan.model_dump_json(indent=2) + "\n")
            run.write_text("plan.pddl", render.pddl_plan_text(plan))
            render.write_gantt(plan, run.path("gantt.png"))
            st.detail = f"{len(plan.actions)} actions, makespan {plan.makespan:.1f}, {plan.engine}"
        progress("plan", f"{len(plan.actions)} actions, makespan {plan.makespan:.1f} s ({plan.engine})", True)
        # -- tree -------------------------------------------------------------------------------------
        from plantorv.execution.compiler import compile_plan
        from plantorv.execution.export import bt_xml, dot_text, text_tree

        with run.step("tree"):
            compiled = compile_plan(plan)
            run.write_text("tree.txt", text_tree(compiled.root, status=False) + "\n")
            run.write_text("tree.dot", dot_text(compiled.root))
            run.write_text("tree.xml", bt_xml(compiled.root))
        # -- execute ----------------------------------------------------------------------------------
        _check_uncertain(plan, opts)
        _check_poses(plan, scene)
        is_real = opts.robot.startswith("ur3")
        if is_real and not opts.execute:
            from plantorv.execution.runner import dry_run

            lines = []
            for action, prims in dry_run(plan, scene):
                lines.append(f"a{action.index} {action.label()} @{action.arm or 'arm1'}")
                lines += ["  " + p.describe().replace("\n", "\n  ") for p in prims]
            run.write_text("execution.log", "dry run: nothing was sent; add --execute to move the robot\n" + "\n".join(lines) + "\n")
            run.end_attempt("dry-run", actions=len(plan.actions))
            progress("execute", "dry run: target poses written to execution.log; nothing was sent", True)
            return SolveResult("dry-run", run.attempt, {}, None, replans)
        if is_real:
            if opts.confirm is None:
                raise ExecutionError("refusing to move a real robot without confirmation: no terminal to ask on; pass --yes")
            if not opts.confirm(f"Move the robot at {opts.robot} through {len(plan.actions)} actions?"):
                raise ExecutionError("not confirmed; nothing was sent")
        report = _execute(run, plan, scene, opts, source)
        progress("execute", report.summary().splitlines()[0], report.success)
        # -- verify: look again -----------------------------------------------------------------------
        with run.step("verify") as st:
            # A robot other than the simulated one does not move the simulated world: re-rendering it
            # would show the old state, so such a run cannot be verified by looking again.
            acts_on_source = source.world is None or opts.robot == "sim"
            cap = source.capture(run, "world_after.json") if acts_on_source else None
            if cap is None:
                scene = None
                st.status, st.detail = "skipped", "no frame after execution"
            else:
                before_scene, scene = scene, perceive_capture(cap, opts)
                after = knowledge_of(scene)
                scene, after, tracked = _reidentified(before_scene, kb.state, scene, after, report)
                if tracked:
                    run.write_text("tracked.txt", "\n".join(tracked) + "\n")
                # The task's goal, checked by object class and count against the new scene (symbols are
                # not stable across perceptions), and the goal re-grounded in the new scene.
                holds_by_class, lost = verify_by_class(first_goal.atoms, first_state, after.state)
                holds: dict[str, bool] = dict(holds_by_class)
                regrounding_note = ""
                try:
                    goal_after = parse_instruction(opts.instruction, after.state, parser=opts.parser,
                                                   options=opts.parser_options)
                    holds.update({f"{a} (re-grounded)": v for a, v in verify(goal_after, after.state).items()})
                except GoalError as exc:
                    # The class check above is the verdict; a re-grounding failure (e.g. one object seen
                    # as two, making a phrase ambiguous) is recorded but does not by itself fail the task.
                    regrounding_note = f"goal could not be re-grounded: {exc.one_line()}"
                    log.warning("%s", regrounding_note)
                st.detail = "; ".join([*lost, regrounding_note] if regrounding_note else lost)
                run.write_text("verify.json", _verify_text(first_goal, holds, scene.provenance.source, lost,
                                                           [regrounding_note] if regrounding_note else []))
        if cap is None:
            run.end_attempt("unverified" if report.success else "failed", actions=len(plan.actions), reason=report.reason)
            if not report.success:
                return SolveResult("failed", run.attempt, {}, report.reason, replans)
            return SolveResult("unverified", run.attempt, {}, "no frame after execution to verify with", replans)
        verified = {str(a): v for a, v in holds.items()}
        unmet = [a for a, v in verified.items() if not v] + lost
        if report.success and holds and not unmet:
            run.end_attempt("verified", actions=len(plan.actions))
            regrounded = sum(k.endswith(" (re-grounded)") for k in verified)
            again = ", and again as re-read from the new photo" if regrounded else ""
            progress("verify", f"all {len(verified) - regrounded} goal atoms hold{again}", True)
            return SolveResult("verified", run.attempt, verified, None, replans)
        why = f"action failed: {report.reason}" if not report.success else f"unmet after execution: {', '.join(unmet) or 'goal not re-grounded'}"
        run.end_attempt("replan" if replans < opts.max_replans else "failed", actions=len(plan.actions), reason=why)
        progress("verify", why, False)
        if replans >= opts.max_replans:
            return SolveResult("failed", run.attempt, verified, f"{why} (after {replans} replans)", replans)
        replans += 1


def _carried(first_goal: Any, first_state: Any, state: Any, exc: GoalError) -> Any:
    """The first photo's goal in this photo's symbols, when the sentence no longer grounds here."""
    from plantorv.knowledge.goals import finish
    from plantorv.knowledge.track import carry_goal

    atoms = carry_goal(first_goal.atoms, first_state, state)
    if atoms is None:
        raise exc
    log.info("the instruction no longer grounds (%s); carrying the first photo's goal over", exc.one_line())
    note = f"the goal of the first photo, carried over ({exc.one_line()})"
    return finish(first_goal.model_copy(update={"atoms": atoms, "notes": (note,), "derivations": (), "left_out": (),
                                                "resolved": {}}), state)


def _reidentified(before_scene: Scene, before: Any, scene: Scene, after: Any, report: Any) -> tuple[Scene, Any, list[str]]:
    """The after-photo's objects read as the robot's record says they are: the stacks it built (one
    mask for two blocks, misread colours), two blocks it left in a tray seen as one, then masks renamed
    to the known object they are. ``after``: the photo's knowledge base, returned rebuilt where a rule
    changed the scene."""
    from plantorv.knowledge.track import reidentify
    from plantorv.knowledge.track_stacks import resolve_stacks
    from plantorv.knowledge.track_trays import resolve_trays

    places = ("in", "on", "on_table")
    start = {a for a in before.atoms if a.predicate in places}
    end = {a for a in report.final_atoms if a.predicate in places}
    moved = {a.args[0] for a in start ^ end}
    scene, stacks = resolve_stacks(before_scene, before, scene, after.state, end, moved, report.final_boxes)
    if stacks:
        after = knowledge_of(scene)
    scene, trays = resolve_trays(before_scene, before, scene, after.state, end)
    if trays:
        after = knowledge_of(scene)
    scene, renamed = reidentify(before, scene, after.state, end, moved)
    if renamed:
        after = knowledge_of(scene)
    return scene, after, stacks + trays + renamed


def _joints_of(robot: Any) -> tuple[float, ...] | None:
    try:
        q = robot.joint_positions()
    except PlantorvError as exc:  # a robot that cannot say leaves the keep-out to its base
        log.info("joint angles of %s: %s", robot, exc)
        return None
    return tuple(q) if q is not None else None


def _execute(run: RunFolder, plan: Any, scene: Scene, opts: SolveOptions, source: FrameSource) -> Any:
    from plantorv.execution.runner import execute_plan
    from plantorv.perception.footprints import complete_footprints

    with run.step("execute") as st:
        world = source.world
        bots = _robots(plan, opts, world)
        try:
            report = execute_plan(plan, complete_footprints(scene), bots, speed=opts.speed, accel=opts.accel)
        finally:
            # Injected faults are for the whole run, not per attempt: carry over what is left.
            opts.slip_grasps = sum(int(getattr(b, "slip_grasps", 0)) for b in bots.values()) if opts.robot == "sim" else 0
            if len(bots) == 1 and world is None:
                # Where the arm stopped is in the next real photo: its keep-out. (The simulator renders no
                # arm, so there the keep-out would only hide what the arm let go of.)
                opts.joints = _joints_of(next(iter(bots.values()))) or opts.joints
            for b in bots.values():
                try:
                    b.close()
                except PlantorvError as exc:  # closing must not hide the execution result
                    log.warning("closing %s: %s", b, exc)
        log_lines = [report.summary(), "", "robot commands:"] + [f"  {c}" for c in report.commands]
        run.write_text("execution.log", "\n".join(log_lines) + "\n")
        st.detail = report.summary().splitlines()[0]
        if not report.success:
            st.status = "failed"
    return report
