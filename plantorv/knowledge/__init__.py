"""Knowledge layer: scene → clingo facts and derived relations; instruction → goal atoms.

- :mod:`.symbols`   stable PDDL/ASP-safe names and the two-way SymbolTable
- :mod:`.facts`     ``build_kb`` / ``build_state``: facts text, clingo (``domains/relations.lp``), state
- :mod:`.geometry`  work frame (base, or table frame from the support plane), table height, regions
- :mod:`.spots`     free spots on a tray's floor for an object and the gripper's fingers (``room/1``)
- :mod:`.goals`     ``parse_instruction`` (grammar default, ``llm`` opt-in) + ``check_goal`` / ``verify``
- :mod:`.grammar`, :mod:`.chunks`, :mod:`.resolve`  the deterministic instruction grammar
- :mod:`.llm`       the LLM goal parser (schema-bound, clingo-checked, bounded repairs)
- :mod:`.checks`    goal checks by clingo (``domains/goalcheck.lp``)
- :mod:`.explain`   ``plantorv explain`` text

The symbolic state it builds (atoms, goals) is :mod:`plantorv.model.symbolic`; ground-truth scenes of a
synthetic world come from :mod:`plantorv.sim.scene`.
"""
