"""Tag normalisation: how a predicted tag and a reference name are made comparable.

The paper lower-cases and strips both sides, then applies aliases (the newest version maps every "robotic
arm" variant to "robot base"), ignores "unknown object" predictions, and leaves "robot base" out of the
pixel error because its marker is not on the arm. plantorv also folds runs of inner whitespace, so the
reference implementation's label strings with two leading or doubled spaces compare equal to clean ones.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

from pydantic import Field, field_validator

from plantorv.model.base import Frozen

PAPER_ALIASES: dict[str, str] = {
    "robotic arm": "robot base",
    "full robotic arm": "robot base",
    "partial robotic arm": "robot base",
}
PAPER_IGNORED: tuple[str, ...] = ("unknown object",)
PAPER_LOCALIZATION_EXCLUDED: tuple[str, ...] = ("robot base",)


def fold(tag: str) -> str:
    """Lower-case, strip and collapse inner whitespace."""
    return " ".join(tag.lower().split())


class TagRules(Frozen):
    """Aliases (raw → canonical), ignored predictions and names left out of the localisation error.

    All entries are stored folded, so the rules themselves are insensitive to case and spacing.
    """

    aliases: dict[str, str] = Field(default_factory=lambda: dict(PAPER_ALIASES))
    ignored: tuple[str, ...] = PAPER_IGNORED
    localization_excluded: tuple[str, ...] = PAPER_LOCALIZATION_EXCLUDED

    @field_validator("aliases", mode="before")
    @classmethod
    def _fold_aliases(cls, v: object) -> object:
        if isinstance(v, Mapping):
            return {fold(str(k)): fold(str(val)) for k, val in v.items()}
        return v

    @field_validator("ignored", "localization_excluded", mode="before")
    @classmethod
    def _fold_list(cls, v: object) -> object:
        if isinstance(v, str):
            v = [v]
        if isinstance(v, Iterable):
            return tuple(fold(str(x)) for x in v)
        return v

    def normalize(self, tag: str) -> str:
        t = fold(tag)
        return self.aliases.get(t, t)

    def is_ignored(self, tag: str) -> bool:
        """True for a prediction that the metrics skip entirely (after normalisation)."""
        return self.normalize(tag) in self.ignored

    def counts_for_localization(self, name: str) -> bool:
        return self.normalize(name) not in self.localization_excluded
