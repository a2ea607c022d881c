"""cargen_fe: hip cartilage and FEBio models from segmented bone surfaces.

The public API is re-exported here; see the README for the pipeline.
"""

from __future__ import annotations

from ._version import __version__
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

#: Main entry points, imported on first use (so ``import cargen_fe`` stays light).
_LAZY = {
    "read_surface": ("cargen_fe.io", "read_surface"),
    "write_surface": ("cargen_fe.io", "write_surface"),
    "clean_surface": ("cargen_fe.cleaning", "clean_surface"),
    "HipParams": ("cargen_fe.cartilage.params", "HipParams"),
    "load_params": ("cargen_fe.cartilage.params", "load_params"),
    "generate_hip_cartilage": ("cargen_fe.cartilage.generate", "generate_hip_cartilage"),
    "Cartilage": ("cargen_fe.cartilage.model", "Cartilage"),
    "hip_phantom": ("cargen_fe.phantom", "hip_phantom"),
    "mesh_hip": ("cargen_fe.meshing.hip", "mesh_hip"),
    "quality_report": ("cargen_fe.meshing.quality", "quality_report"),
    "Scenario": ("cargen_fe.febio.scenario", "Scenario"),
    "load_scenario": ("cargen_fe.febio.scenario", "load_scenario"),
    "write_feb": ("cargen_fe.febio.writer", "write_feb"),
    "validate_feb": ("cargen_fe.febio.validate", "validate_feb"),
    "run_febio": ("cargen_fe.febio.runner", "run_febio"),
    "read_xplt": ("cargen_fe.febio.xplt", "read_xplt"),
    "PipelineOptions": ("cargen_fe.pipeline", "PipelineOptions"),
    "run_pipeline": ("cargen_fe.pipeline", "run_pipeline"),
}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        mod, attr = _LAZY[name]
        return getattr(importlib.import_module(mod), attr)
    raise AttributeError(f"module 'cargen_fe' has no attribute {name!r}")


__all__ = [
    *_LAZY,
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
