"""cargen_fe: hip cartilage and FEBio models from segmented bone surfaces.

The public API is re-exported here; see the README for the pipeline.
"""

from __future__ import annotations

__version__ = "0.1.0"

from .errors import (  # noqa: E402
    CargenError,
    CartilageError,
    FebioNotFoundError,
    GeometryError,
    InputError,
    MeshingError,
    PipelineError,
    QualityError,
    ResultsError,
    SolverError,
    ValidationError,
)
from .part import Part  # noqa: E402
from .surface import Surface  # noqa: E402

__all__ = [
    "__version__",
    "CargenError",
    "CartilageError",
    "FebioNotFoundError",
    "GeometryError",
    "InputError",
    "MeshingError",
    "PipelineError",
    "QualityError",
    "ResultsError",
    "SolverError",
    "ValidationError",
    "Part",
    "Surface",
]
