"""cargen_fe: hip cartilage (and the pelvis's gap layers) and FEBio models from segmented
bone surfaces.

The public API, imported explicitly (``import cargen_fe`` takes about 0.5-1 s, most of it
scipy; see the README's architecture section for the stages and the values between them).

Examples
--------
>>> import cargen_fe as cf
>>> ph = cf.hip_phantom(4.0)
>>> hip = cf.generate_hip_cartilage(ph.femur, ph.pelvis)
>>> round(hip.femoral_measures.max_thickness, 1) > 0
True
"""

from __future__ import annotations

from ._version import __version__
from .batch import BatchOptions, Cohort, CohortError, load_cohort, run_batch
from .cartilage.bone_repair import JointRepair, repair_joint_bones
from .cartilage.gap import GapCartilage, generate_gap_cartilage
from .cartilage.gap_checks import GapChecks, GapMeasures, gap_checks, gap_measures
from .cartilage.gap_params import GapParams, PubicParams, SacroiliacParams
from .cartilage.generate import HipCartilage, generate_hip_cartilage
from .cartilage.joint import JointSpace
from .cartilage.measures import CartilageMeasures
from .cartilage.model import Cartilage
from .cartilage.params import (
    AcetabularParams,
    BoneMeshParams,
    FemoralParams,
    HipParams,
    InterfaceParams,
    JointParams,
    RepairParams,
    ThicknessParams,
    load_params,
)
from .cleaning import clean_surface
from .config import override
from .errors import (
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
from .febio.gap_writer import GapLoad, write_gap_feb
from .febio.progress import ProgressReader, SolveProgress
from .febio.reader import read_feb_parts
from .febio.runner import RunResult, run_febio
from .febio.scenario import Scenario, load_scenario
from .febio.validate import validate_feb
from .febio.writer import FebWriteResult, write_feb
from .febio.xplt import PlotFile, read_xplt
from .io import read_surface, write_surface
from .meshing.adapt import AdaptedBones, AdaptReport, adapt_bones
from .meshing.gap import gap_layer_part, mesh_gap, mesh_hip_with_sacrum
from .meshing.hip import HipMesh, HipMeshOptions, mesh_hip
from .meshing.quality import QualityReport, QualityThresholds, quality_report
from .part import HIP_PARTS, Part
from .phantom import GapPhantom, HipPhantom, gap_phantom, hip_phantom, sacrum_phantom
from .pipeline import PipelineOptions, PipelineResult, run_pipeline
from .results.contact import ContactSmoothness, contact_smoothness, nodal_pressure
from .results.locate import load_results
from .results.summary import ResultsSummary
from .stages import (
    BonesOptions,
    CartilageOptions,
    GapLayer,
    GapOptions,
    SolveOptions,
    StageOutput,
    bones_stage,
    cartilage_stage,
    feb_stage,
    gap_stage,
    mesh_stage,
    report_stage,
    solve_stage,
)
from .surface import Surface

__all__ = [
    "__version__",
    # values between the stages
    "Surface", "Part", "HIP_PARTS", "Cartilage", "HipCartilage", "CartilageMeasures", "HipMesh",
    "Scenario", "PlotFile", "ResultsSummary", "StageOutput", "FebWriteResult", "RunResult",
    "QualityReport", "PipelineResult", "JointSpace", "JointRepair", "AdaptReport",
    "AdaptedBones",
    # settings
    "HipParams", "FemoralParams", "AcetabularParams", "ThicknessParams", "JointParams",
    "RepairParams", "InterfaceParams", "BoneMeshParams", "HipMeshOptions",
    "QualityThresholds", "BonesOptions", "CartilageOptions", "SolveOptions", "PipelineOptions",
    "override",
    "load_params", "load_scenario", "BatchOptions", "Cohort", "load_cohort",
    # functions
    "read_surface", "write_surface", "clean_surface", "hip_phantom", "HipPhantom",
    "adapt_bones", "generate_hip_cartilage", "repair_joint_bones", "mesh_hip",
    "quality_report", "write_feb", "validate_feb", "read_feb_parts", "run_febio", "read_xplt",
    "load_results",
    "bones_stage", "cartilage_stage", "mesh_stage", "feb_stage", "solve_stage", "report_stage",
    "run_pipeline", "run_batch",
    # errors
    "CargenError", "InputError", "GeometryError", "CartilageError", "MeshingError",
    "QualityError", "ValidationError", "SolverError", "FebioNotFoundError", "ResultsError",
    "PipelineError", "CohortError",
]
# the gap joints (sacroiliac, pubic): values, settings, functions
__all__ += [
    "GapCartilage", "GapMeasures", "GapChecks", "GapLayer", "GapParams", "SacroiliacParams",
    "PubicParams", "GapOptions", "GapLoad", "GapPhantom", "generate_gap_cartilage",
    "gap_checks", "gap_measures", "gap_layer_part", "mesh_gap", "mesh_hip_with_sacrum",
    "write_gap_feb", "gap_stage", "gap_phantom", "sacrum_phantom",
]

#: Solve progress and contact-pressure smoothness (issue 13).
__all__ += ["SolveProgress", "ProgressReader", "ContactSmoothness", "contact_smoothness",
            "nodal_pressure"]
