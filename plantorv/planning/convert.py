"""Engine output → a validated unified-planning plan → the :class:`Plan` file execution reads.

Every plan is checked with unified-planning's time-triggered validator against the problem it was made
for; an invalid plan raises :class:`PlanningError`. Conditions and effects are grounded from the domain
actions and translated to the knowledge vocabulary (``in/on/on_table/clear/at_region``); internal
predicates (arm, lock and reach bookkeeping) stay in the PDDL only.
"""

from __future__ import annotations

from fractions import Fraction
from typing import Any

from plantorv.errors import PlanningError
from plantorv.model.plan import MotionStep, PlanAction
from plantorv.model.symbolic import PREDICATES, Atom
from plantorv.planning.engines import RawAction
from plantorv.planning.names import names_of

# Motion primitives per domain action: (kind, index of the target parameter, target kind). Every action
# has the arm first and the object it moves second.
STEPS: dict[str, tuple[tuple[str, int | None, str | None], ...]] = {
    "move_table_to_tray": (("pick", None, None), ("place", 2, "tray")),
    "move_tray_to_tray": (("pick", None, None), ("place", 3, "tray")),
    "pick_up": (("pick", None, None),),
    "unstack": (("pick", None, None),),
    "pick_from_table": (("pick", None, None),),
    "pick_from_table_freeing": (("pick", None, None),),
    "pick_from_table_opening": (("pick", None, None),),
    "pick_from_region": (("pick", None, None),),
    "pick_from_tray": (("pick", None, None),),
    "pick_from_tray_freeing": (("pick", None, None),),
    "pick_from_tray_opening": (("pick", None, None),),
    "put_down": (("place", None, "table"),),
    "stack": (("place", 2, "block"),),
    "put_in_tray": (("place", 2, "tray"),),
    "put_in_region": (("place", 2, "region"),),
}


def to_up_plan(problem: Any, actions: list[RawAction]) -> Any:
    from unified_planning.plans import ActionInstance, TimeTriggeredPlan

    timed = []
    for start, name, params, duration in actions:
        try:
            action = problem.action(name)
            objs = tuple(problem.object(p) for p in params)
        except Exception as exc:  # noqa: BLE001 - an engine named something the problem lacks
            raise PlanningError(f"engine plan names an unknown action or object: {name}{params}: {exc}") from exc
        timed.append((Fraction(start), ActionInstance(action, objs), Fraction(duration)))
    return TimeTriggeredPlan(timed)


_VALIDATOR_CLS: Any = None


def _validator_class() -> Any:
    """unified-planning's TimeTriggeredPlanValidator with an O(log n) state lookup.

    The stock ``_states_in_interval`` scans the whole trace for every condition (quadratic: 0.8 s for
    100 moves). It runs only once the trace is complete, so a bisect over its sorted times yields exactly
    the same states in the same order; everything else is the stock validator.
    """
    global _VALIDATOR_CLS
    if _VALIDATOR_CLS is not None:
        return _VALIDATOR_CLS
    from bisect import bisect_left, bisect_right

    from unified_planning.engines.plan_validator import TimeTriggeredPlanValidator

    class BisectTimeTriggeredPlanValidator(TimeTriggeredPlanValidator):  # type: ignore[misc]
        _keys_cache: tuple[int, int, list[Fraction]] | None = None

        def _sorted_times(self, trace: dict[Fraction, Any]) -> list[Fraction]:
            c = self._keys_cache
            if c is None or c[0] != id(trace) or c[1] != len(trace):
                c = (id(trace), len(trace), sorted(trace))
                self._keys_cache = c
            return c[2]

        def _states_in_interval(self, trace: dict[Fraction, Any], start: Fraction, end: Fraction | None,
                                open_interval: bool) -> Any:
            keys = self._sorted_times(trace)
            i = bisect_left(keys, start)
            j = bisect_right(keys, start)
            before_time = keys[i - 1] if i > 0 and keys[i - 1] > -1 else Fraction(-1)
            equal_time = keys[j - 1] if j > 0 and keys[j - 1] > -1 else Fraction(-1)
            stop = len(keys) if end is None else bisect_left(keys, end)
            if not open_interval:
                yield before_time, trace[before_time]
            if equal_time != before_time and equal_time != end:
                yield equal_time, trace[equal_time]
            for x in keys[j:stop]:
                yield x, trace[x]

    _VALIDATOR_CLS = BisectTimeTriggeredPlanValidator
    return _VALIDATOR_CLS


def validate(problem: Any, up_plan: Any, engine: str) -> None:
    """Raise unless unified-planning's time-triggered validator accepts the plan."""
    from unified_planning.engines import ValidationResultStatus

    with _validator_class()() as validator:
        validator.skip_checks = True
        result = validator.validate(problem, up_plan)
    if result.status != ValidationResultStatus.VALID:
        reason = getattr(result, "reason", None)
        bad = getattr(result, "inapplicable_action", None)
        detail = f"{reason.name.lower() if reason is not None else 'invalid'}" + (f" at {bad}" if bad is not None else "")
        raise PlanningError(f"the plan from {engine} is invalid ({detail}); not returned")


def _atom(node: Any, binding: dict[str, str]) -> tuple[Atom, bool] | None:
    """A (possibly negated) fluent expression over parameters as a ground atom."""
    negated = node.is_not()
    if negated:
        node = node.arg(0)
    if not node.is_fluent_exp():
        return None
    args = []
    for a in node.args:
        if a.is_parameter_exp():
            args.append(binding[a.parameter().name])
        elif a.is_object_exp():
            args.append(a.object().name)
        else:
            return None
    return Atom(predicate=node.fluent().name, args=tuple(args)), negated


def _conjuncts(node: Any) -> list[Any]:
    return list(node.args) if node.is_and() else [node]


def ground(action: Any, params: tuple[str, ...]) -> dict[str, tuple[Atom, ...]]:
    """Conditions and effects of a durative action instance, in the knowledge vocabulary."""
    binding = {p.name: v for p, v in zip(action.parameters, params, strict=True)}
    out: dict[str, list[Atom]] = {k: [] for k in ("at_start", "over_all", "at_end", "start_add", "start_del", "end_add", "end_del")}
    for interval, conds in action.conditions.items():
        if interval.lower != interval.upper:
            key = "over_all"
        else:
            key = "at_start" if interval.lower.is_from_start() else "at_end"
        for c in conds:
            for n in _conjuncts(c):
                got = _atom(n, binding)
                if got is not None and not got[1]:
                    out[key].append(got[0])
    for timing, effects in action.effects.items():
        prefix = "start" if timing.is_from_start() else "end"
        for e in effects:
            got = _atom(e.fluent, binding)
            if got is None or not e.value.is_bool_constant():
                continue
            out[f"{prefix}_{'add' if e.value.bool_constant_value() else 'del'}"].append(got[0])
    return {k: tuple(a for a in v if a.predicate in PREDICATES) for k, v in out.items()}


def ground_all(action: Any, params: tuple[str, ...]) -> dict[str, tuple[Atom, ...]]:
    """Like :func:`ground` but keeps internal predicates (for the partial-order analysis)."""
    binding = {p.name: v for p, v in zip(action.parameters, params, strict=True)}
    conds: list[Atom] = []
    for _, cs in action.conditions.items():
        for c in cs:
            for n in _conjuncts(c):
                got = _atom(n, binding)
                if got is not None:
                    conds.append(got[0])
    adds: list[Atom] = []
    dels: list[Atom] = []
    for _, effects in action.effects.items():
        for e in effects:
            got = _atom(e.fluent, binding)
            if got is not None and e.value.is_bool_constant():
                (adds if e.value.bool_constant_value() else dels).append(got[0])
    return {"cond": tuple(conds), "add": tuple(adds), "del": tuple(dels)}


def steps_for(name: str, params: tuple[str, ...]) -> tuple[MotionStep, ...]:
    return tuple(
        MotionStep(
            kind=kind,  # type: ignore[arg-type]
            object=params[1],
            target=params[target] if target is not None else None,
            target_kind=target_kind,  # type: ignore[arg-type]
        )
        for kind, target, target_kind in STEPS.get(name, ())
    )


def arm_names(problem: Any) -> set[str]:
    """The PDDL names of the problem's arms (the objects of type ``arm``)."""
    arm_type = next((t for t in problem.user_types if t.name == "arm"), None)
    return {o.name for o in problem.all_objects if o.type == arm_type} if arm_type is not None else set()


def plan_actions(problem: Any, up_plan: Any) -> list[PlanAction]:
    """The plan's actions over the state's symbols (PDDL names read back: :mod:`plantorv.planning.names`)."""
    out = []
    arm_type = next((t for t in problem.user_types if t.name == "arm"), None)
    back = {v: k for k, v in names_of(problem).items()}
    ordered = sorted(up_plan.timed_actions, key=lambda x: (x[0], x[1].action.name))
    for i, (start, ai, d) in enumerate(ordered):
        params = tuple(back.get(str(x), str(x)) for x in ai.actual_parameters)
        arm = next((s for s, x in zip(params, ai.actual_parameters, strict=True)
                    if x.is_object_exp() and x.object().type == arm_type), None)
        g = ground(ai.action, params)
        out.append(
            PlanAction(
                index=i,
                name=ai.action.name,
                parameters=params,
                start=round(float(start), 6),
                duration=round(float(d), 6),
                arm=arm,
                steps=steps_for(ai.action.name, params),
                **g,
            )
        )
    return out
