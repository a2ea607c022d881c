"""A published FE or pressure-film result of joint contact, to set a model's answer beside.

Every value carries its source. The ranges are what the papers report; ``None`` where a
paper gives no number for the quantity. The joints' references are with their load cases
(:mod:`.hip_cases`, :mod:`.shoulder_cases`); :func:`.cases.references_for` finds a case's.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..records import Record

__all__ = ["Reference"]


@dataclass(frozen=True)
class Reference(Record):
    """One study's result for one load case.

    Attributes
    ----------
    study : str
    cases : tuple of str
        The load cases it is compared with (:mod:`.cases`): a case's name, or a prefix ending
        in ``*`` (``"stairs*"``: every stair case).
    peak_mpa, mean_mpa : tuple of (float, float) or None
        The peak and mean contact pressure: (low, high), or (mean - SD, mean + SD).
    area_mm2 : tuple of (float, float) or None
    area_share : float or None
        Contact area as a share of the socket's cartilage area.
    text : str
        The result as the paper states it.
    source : str
    """

    study: str
    cases: tuple[str, ...]
    peak_mpa: tuple[float, float] | None
    mean_mpa: tuple[float, float] | None
    area_mm2: tuple[float, float] | None
    area_share: float | None
    text: str
    source: str

    def matches(self, case: str) -> bool:
        """The reference is for ``case`` (by name or prefix)."""
        return any(case == c or (c.endswith("*") and case.startswith(c[:-1]))
                   for c in self.cases)
