"""Exceptions raised by cargen_fe.

Every error the library raises on purpose derives from :class:`CargenError`, so callers
(and the CLI) can catch one type and show one clear line. The message always names the
thing at fault: a file, a part, a stage, with the numbers that matter.
"""

from __future__ import annotations


class CargenError(Exception):
    """Base class of every error cargen_fe raises on purpose.

    ``exit_code`` is what the CLI exits with: 2 bad input or usage, 1 a job that ran but
    whose result failed a check, 3 FEBio missing.
    """

    exit_code: int = 2


class InputError(CargenError):
    """An input file or value is missing, unreadable or not what is needed."""


class GeometryError(CargenError):
    """A geometric step cannot proceed (for example a region became empty)."""


class CartilageError(GeometryError):
    """Cartilage generation failed at a named step."""


class MeshingError(CargenError):
    """A volumetric mesher failed, timed out, is missing, or returned nothing usable."""

    exit_code = 1


class QualityError(MeshingError):
    """Element quality is below the configured thresholds."""

    exit_code = 1


class ValidationError(CargenError):
    """A written or read FEBio model breaks a schema or semantic rule."""

    exit_code = 1


class SolverError(CargenError):
    """FEBio is missing, failed, or ended abnormally."""

    exit_code = 1


class FebioNotFoundError(SolverError):
    """No FEBio executable could be found."""

    exit_code = 3


class ResultsError(CargenError):
    """A FEBio output file (plot file, logfile) is unreadable, truncated or foreign."""


class PipelineError(CargenError):
    """A pipeline stage failed; carries the stage name."""

    def __init__(self, stage: str, message: str, hint: str = "", exit_code: int = 2) -> None:
        self.stage = stage
        self.hint = hint
        self.exit_code = exit_code
        text = f"stage '{stage}' failed: {message}"
        if hint:
            text += f" (try: {hint})"
        super().__init__(text)
