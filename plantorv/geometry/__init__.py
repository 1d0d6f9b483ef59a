"""Pure table-plane geometry shared by knowledge and execution (a base package, like model and sim).

- :mod:`.placing`  the 2F-85's finger geometry and clearances, and the tray-spot search: where an
  object and the open fingers fit in a tray. Knowledge's ``room(T)`` and execution's tray placement
  both call it, so the two cannot disagree about what fits.

- :mod:`.ur3`  the UR3's DH parameters and joint frames: execution's kinematics, perception's keep-out
  for the arm's own links.

Imports only :mod:`plantorv.sim.objects` (``Footprint``) and numpy; nothing of perception, knowledge,
planning or execution.
"""
