"""Planning layer: facts + goal → PDDL 2.1 durative problem → validated temporal plan."""
