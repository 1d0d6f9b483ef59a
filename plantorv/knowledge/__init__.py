"""Knowledge layer: scene → clingo facts and derived relations; instruction → goal atoms."""
