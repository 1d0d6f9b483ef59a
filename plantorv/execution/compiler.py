"""Plan → py_trees tree, one fixed subtree per durative action (the PlanSys2 pattern).

Each action becomes::

    Timeout(budget) ─ Sequence(memory) ─ [wait for cross-arm predecessors]
                                        ─ at-start check ─ start effects
                                        ─ EternalGuard(over-all) ─ motion
                                        ─ at-end check ─ end effects ─ mark done

Actions of one arm form a Sequence with memory in an order consistent with ``Plan.orderings``;
arms run under a Parallel, and an ordering between actions of different arms becomes an explicit
wait node, so parallel branches stay correct whatever the tick timing.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass

import py_trees
from py_trees.common import ParallelPolicy

from plantorv.errors import ExecutionError
from plantorv.execution.context import ActionRecord, ExecContext, new_namespace
from plantorv.execution.leaves import (
    ApplyEffects,
    CheckAtoms,
    ClockTimeout,
    MarkDone,
    RunMotion,
    WaitForAction,
    over_all_guard,
)
from plantorv.model.plan import Plan, PlanAction

# A plan's durations estimate nominal motion time; the budget leaves room for slow speeds and
# retries of the gripper, and the floor covers plans whose durations are abstract units.
TIMEOUT_FACTOR = 4.0
TIMEOUT_FLOOR_S = 60.0


def action_budget_s(action: PlanAction, factor: float = TIMEOUT_FACTOR, floor_s: float = TIMEOUT_FLOOR_S) -> float:
    return max(floor_s, factor * float(action.duration))


@dataclass
class CompiledTree:
    plan: Plan
    root: py_trees.behaviour.Behaviour
    ctx: ExecContext
    order: dict[str, list[int]]  # arm → action indices in execution order
    waits: dict[int, list[int]]  # action → actions of other arms it waits for

    @property
    def tree(self) -> py_trees.trees.BehaviourTree:
        return py_trees.trees.BehaviourTree(self.root)


def default_arm(plan: Plan) -> str:
    return plan.state.arms[0].symbol if plan.state.arms else "arm1"


def execution_order(plan: Plan) -> list[PlanAction]:
    """A topological order of the actions under ``Plan.orderings``, earliest start first among ties."""
    by_index = {a.index: a for a in plan.actions}
    if len(by_index) != len(plan.actions):
        raise ExecutionError("plan has duplicate action indices; re-run the planner")
    succ: dict[int, set[int]] = {i: set() for i in by_index}
    indeg = dict.fromkeys(by_index, 0)
    for o in plan.orderings:
        for i in (o.before, o.after):
            if i not in by_index:
                raise ExecutionError(f"plan ordering {o.before} -> {o.after} names action {i}, which the plan does not have")
        if o.after not in succ[o.before]:
            succ[o.before].add(o.after)
            indeg[o.after] += 1
    heap = [(by_index[i].start, i) for i, d in indeg.items() if d == 0]
    heapq.heapify(heap)
    out: list[PlanAction] = []
    while heap:
        _, i = heapq.heappop(heap)
        out.append(by_index[i])
        for j in sorted(succ[i]):
            indeg[j] -= 1
            if indeg[j] == 0:
                heapq.heappush(heap, (by_index[j].start, j))
    if len(out) != len(by_index):
        stuck = sorted(i for i, d in indeg.items() if d > 0)
        raise ExecutionError(f"plan orderings form a cycle through actions {stuck}; the plan cannot be executed")
    return out


def action_subtree(action: PlanAction, arm: str, ctx: ExecContext, waits: list[int], budget_s: float) -> py_trees.behaviour.Behaviour:
    label = action.label()
    record = ctx.records.setdefault(action.index, ActionRecord(action.index, label, arm))
    tag = f"a{action.index}"
    children: list[py_trees.behaviour.Behaviour] = [
        WaitForAction(f"{tag} wait for a{w}", ctx, w, record) for w in waits
    ]
    motion = RunMotion(f"{tag} motion", ctx, action, record)
    children += [
        CheckAtoms(f"{tag} at-start", ctx, action.at_start, "at-start", record),
        ApplyEffects(f"{tag} start effects", ctx, action.start_add, action.start_del, record),
        over_all_guard(f"{tag} over-all", ctx, motion, action.over_all, record),
        CheckAtoms(f"{tag} at-end", ctx, action.at_end, "at-end", record),
        ApplyEffects(f"{tag} end effects", ctx, action.end_add, action.end_del, record),
        MarkDone(f"{tag} done", ctx, record),
    ]
    seq = py_trees.composites.Sequence(name=f"{tag} {label} @{arm}", memory=True, children=children)
    return ClockTimeout(f"{tag} timeout {budget_s:.0f}s", seq, budget_s, ctx, record)


def compile_plan(
    plan: Plan,
    ctx: ExecContext | None = None,
    *,
    timeout_factor: float = TIMEOUT_FACTOR,
    timeout_floor_s: float = TIMEOUT_FLOOR_S,
) -> CompiledTree:
    """Build the tree; the world state on the blackboard starts as the plan's initial atoms."""
    if plan.user_pddl is not None:
        raise ExecutionError(f"this is a plan for the user's domain {plan.domain!r} ({plan.user_pddl[0]}); "
                             "plantorv executes only plans it made from a scene (plantorv plan SCENE ...)")
    ctx = ctx or ExecContext(namespace=new_namespace())
    arm_of = {a.index: a.arm or default_arm(plan) for a in plan.actions}
    order: dict[str, list[int]] = {}
    for a in execution_order(plan):
        order.setdefault(arm_of[a.index], []).append(a.index)
    waits: dict[int, list[int]] = {}
    for o in plan.orderings:
        if arm_of[o.before] != arm_of[o.after] and o.before not in waits.setdefault(o.after, []):
            waits[o.after].append(o.before)
    by_index = {a.index: a for a in plan.actions}
    branches = []
    for arm, indices in order.items():
        subtrees = [
            action_subtree(by_index[i], arm, ctx, sorted(waits.get(i, [])), action_budget_s(by_index[i], timeout_factor, timeout_floor_s))
            for i in indices
        ]
        branches.append(py_trees.composites.Sequence(name=f"{arm}", memory=True, children=subtrees))
    root: py_trees.behaviour.Behaviour
    if len(branches) == 1:
        root = py_trees.composites.Sequence(name=f"plan {plan.domain}", memory=True, children=branches)
    else:
        root = py_trees.composites.Parallel(
            name=f"plan {plan.domain}", policy=ParallelPolicy.SuccessOnAll(synchronise=True), children=branches
        )
    board = py_trees.blackboard.Client(name="plantorv-compiler", namespace=ctx.namespace)
    board.register_key(key="atoms", access=py_trees.common.Access.WRITE)
    board.register_key(key="done", access=py_trees.common.Access.WRITE)
    board.atoms = set(plan.state.atoms)
    board.done = {}
    return CompiledTree(plan, root, ctx, order, {k: v for k, v in waits.items() if v})
