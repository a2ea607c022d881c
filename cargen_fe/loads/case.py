"""One load case: the force on a joint's head at one instant of an activity, with its sources.

The published cases are the joints' (:mod:`.hip_cases`, :mod:`.shoulder_cases`); a user adds
cases from a TOML file (:func:`.cases.read_load_cases`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..records import Record

__all__ = ["LoadCase", "scaled"]


@dataclass(frozen=True)
class LoadCase(Record):
    """One instant of an activity: the force on the head bone.

    Attributes
    ----------
    name : str
        The case's name on the command line (``walking-heel-strike``).
    joint : str
        The joint preset it is for.
    activity : str
        The activity and instant in words.
    force : (3,) float
        The force on the head, in ``units``, in the frame of the bone ``frame`` names
        (lateral, anterior, superior).
    magnitude_source : str
        Where the magnitude comes from (paper, table or data file).
    direction_source : str
        Where the direction comes from.
    hip_angles : (3,) float or None
        Flexion, adduction, internal rotation (degrees) at the instant, where published;
        None where not.
    note : str
        What is approximate about the case.
    units : {"bw", "N"}
        % body weight (the in-vivo data) or newtons (a cadaver study's applied load).
    frame : {"head", "socket"}
        The head bone's frame or the socket bone's (the joint's frame rules,
        :attr:`cargen_fe.joints.Joint.frames`).
    """

    name: str
    joint: str
    activity: str
    force: tuple[float, float, float]
    magnitude_source: str
    direction_source: str
    hip_angles: tuple[float, float, float] | None = None
    note: str = ""
    units: str = "bw"
    frame: str = "head"

    JSON_EXTRA = ("magnitude",)

    def __post_init__(self) -> None:
        if self.units not in ("bw", "N"):
            raise InputError(f"load case {self.name!r}: units {self.units!r}, not 'bw' or 'N'")
        if self.frame not in ("head", "socket"):
            raise InputError(f"load case {self.name!r}: frame {self.frame!r}, not 'head' or "
                             "'socket'")

    @property
    def magnitude(self) -> float:
        """The resultant, in :attr:`units`."""
        return float(np.linalg.norm(self.force))

    @property
    def per_body_weight(self) -> bool:
        """The case is in % body weight (it needs the subject's body mass)."""
        return self.units == "bw"

    def force_n(self, body_weight_n: float | None) -> np.ndarray:
        """The force in N (components in the case's frame), for a body weight in N (not
        needed by a case in N)."""
        f = np.asarray(self.force, dtype=np.float64)
        if self.units == "N":
            return f
        if body_weight_n is None:
            raise InputError(f"load case {self.name!r} is in % body weight: give the body "
                             "mass")
        return f * body_weight_n / 100.0

    def describe(self) -> str:
        """The force in words: ``233 % BW = (x, y, z) lateral, anterior, superior``."""
        fx, fy, fz = self.force
        u = "% BW" if self.units == "bw" else "N"
        return (f"{self.magnitude:.0f} {u} = ({fx:g}, {fy:g}, {fz:g}) lateral, anterior, "
                "superior")


def scaled(direction: tuple[float, float, float], magnitude: float
           ) -> tuple[float, float, float]:
    """``direction`` scaled to ``magnitude`` (components rounded to 0.01)."""
    n = math.sqrt(sum(c * c for c in direction))
    return tuple(round(c * magnitude / n, 2) for c in direction)  # type: ignore[return-value]
