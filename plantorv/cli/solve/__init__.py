"""``plantorv solve``: one sentence to a finished, verified task (the closed loop wiring every layer)."""
