"""The three prompts: per-object annotation (§4.2), scene inventory (§3.3), VLM-only detection (§8.1).

Label lists are rendered one per line between quotes, so a label's exact spelling is unambiguous
(the reference printed a Python tuple repr by accident).
"""

from __future__ import annotations

from collections.abc import Sequence

from plantorv.perception.base import UNKNOWN_TAG


def _label_block(labels: Sequence[str]) -> str:
    items = [*labels] if UNKNOWN_TAG in labels else [*labels, UNKNOWN_TAG]
    return "\n".join(f'- "{label}"' for label in items)


def annotation_prompt(labels: Sequence[str] | None) -> str:
    head = (
        "You are labelling objects on a robot's tabletop.\n"
        "The FIRST image is the whole scene, the SECOND image is a crop around one object.\n"
        "Describe the main object of the crop, using the full scene as context, and say where it is "
        "relative to the other visible objects (left of, right of, next to, in front of, behind, inside).\n"
    )
    if labels is None:
        tag_rule = (
            "Give a short, specific tag for it that includes its colour and shape "
            '(e.g. "red block", "blue tray"). If you are not sure what it is, use the tag '
            f'"{UNKNOWN_TAG}".\n'
        )
    else:
        tag_rule = (
            "Choose its tag ONLY from this list, copied exactly; if you are not sure, or it is none of "
            f'them, use "{UNKNOWN_TAG}":\n{_label_block(labels)}\n'
        )
    tail = (
        'Answer with bare JSON, no markdown fences, exactly: {"tag": "<tag>", "description": "<one sentence>"}'
    )
    return head + tag_rule + tail


INVENTORY_EXAMPLES = (
    ("tall green tower", "lego block"),
    ("red cube", "block on the left"),
    ("metallic wrench", "the wrench lying next to the box"),
    ("blue tray", "container"),
    ("small yellow block", "second yellow block"),
    ("white bottle", "bottle cap"),
    ("black wallet", "open wallet"),
    ("orange ping-pong ball", "ball near the cup"),
)


def inventory_prompt(task: str | None = None) -> str:
    """List every non-background thing as a short noun phrase (SAM 3 concept prompts)."""
    pairs = "\n".join(f'- good: "{good}"  bad: "{bad}"' for good, bad in INVENTORY_EXAMPLES)
    task_line = (
        f'The task is: "{task}". Put the phrases that matter for it in "task_relevant" as well; '
        'still list every object in "objects".\n'
        if task
        else 'Leave "task_relevant" empty.\n'
    )
    return (
        "List every object on this tabletop as a short noun phrase for a text-prompted segmenter.\n"
        "Rules:\n"
        "- name whole objects or assemblies, never their parts;\n"
        "- make each phrase specific by colour, size or shape;\n"
        "- never single a thing out by position, count, relation or momentary state;\n"
        "- leave out the table or work surface, the walls and the floor;\n"
        "- list each distinct kind of object once.\n"
        f"Examples:\n{pairs}\n{task_line}"
        'Answer with bare JSON, no markdown fences: {"objects": ["..."], "task_relevant": ["..."]}'
    )


def vlm_only_prompt(labels: Sequence[str] | None, width: int, height: int) -> str:
    """One call that replaces segmentation, annotation and depth (the paper's Table I baseline)."""
    if labels is None:
        tag_rule = "Give each a short specific tag including its colour and shape.\n"
    else:
        tag_rule = (
            f'Choose each tag ONLY from this list, copied exactly (use "{UNKNOWN_TAG}" when unsure):\n'
            f"{_label_block(labels)}\n"
        )
    return (
        f"This image is {width} pixels wide and {height} pixels high.\n"
        "List every visible object on the table, each once; do not list the table, walls, floor or "
        "background.\n"
        f"{tag_rule}"
        "For each object give:\n"
        "- \"tag\";\n"
        "- \"description\": one sentence saying where it is relative to the other objects;\n"
        "- \"bbox\": a tight box [x_min, y_min, width, height] in pixels of this image, x to the right "
        "from the left edge, y downwards from the top edge;\n"
        "- \"depth_mm\": your estimate of the distance from the camera to the object's centre in "
        "millimetres.\n"
        'Answer with bare JSON, no markdown fences: {"objects": [{"tag": "...", "description": "...", '
        '"bbox": [0, 0, 0, 0], "depth_mm": 0}]}'
    )
