"""One gripper model (issue #16): the rule file's stroke and margin are geometry's, and the tray-room
search closes across what graspable(O) allows."""

from __future__ import annotations

import pytest

from plantorv.geometry import placing
from plantorv.knowledge import spots
from plantorv.knowledge.asp import default_consts


def test_the_rules_and_the_geometry_share_one_gripper() -> None:
    c = default_consts("relations.lp")
    assert c["gripper_open_mm"] == round(placing.GRIPPER_MAX_WIDTH_M * 1000)
    assert c["grip_margin_mm"] == round(placing.GRASPABLE_MARGIN_M * 1000)
    assert pytest.approx((c["gripper_open_mm"] - c["grip_margin_mm"]) / 1000.0) == spots.MAX_GRIP_M
