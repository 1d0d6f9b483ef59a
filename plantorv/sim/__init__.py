"""The embedded synthetic world: tabletop scenes, an RGB-D ray-caster, ground truth, demo scenes.

Map of the package (frame: robot base, z up, table top at z = 0):

- :mod:`.objects`  ``SimObject`` values, the colour ``PALETTE``, 2-D footprints.
- :mod:`.world`    ``World``: ``get``/``objects``/``placed``/``top_object_at``/``hold``/``place``/``move``/
  ``remove``/``copy``/``check``, JSON ``to_json``/``from_json``/``save``/``load``.
- :mod:`.scenes`   demo scenes (``demo_world``, ``DEMOS``), ``random_world(seed, n)``, and
  ``load_world("sim:demo:<name>" | "sim:random:<seed>[:<n>]" | "sim:file:<path>")``.
- :mod:`.rig`      ``default_rig(scale)``: Femto Mega intrinsics placed over the table; ``rig_to_yaml``.
- :mod:`.render`   ``render(world, rig, RenderSettings)`` → colour, raw depth (depth camera), ArUco image.
- :mod:`.raycast`  the vectorised ray caster; :mod:`.shadows` and :mod:`.antialias` refine the photo.
- :mod:`.sensor`   the ToF depth noise model (``DepthEffects``).
- :mod:`.markers`  ArUco stickers (DICT_6X6_250; world id 1, robot base id 2, objects from 4).
- :mod:`.groundtruth` ``FrameTruth`` per frame; :mod:`.dataset` writes the dataset layout.
- :mod:`.scene`    a ground-truth ``Scene`` straight from a world (no rendering); ``load_scene_or_sim``.
- :mod:`.source`   the one parser of ``sim:`` source strings.

Nothing here imports perception, knowledge, planning or execution.
"""
