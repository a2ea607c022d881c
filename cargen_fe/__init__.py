"""cargen_fe: joint cartilage (the hip, the shoulder, and the gap layers beside a joint) and FEBio
models from segmented bone surfaces.

The public API, imported explicitly (the docs' architecture page,
explanation/architecture, has the stages and the values between them). A joint is a preset
(``HIP``, ``SHOULDER``): one chain of stages serves every joint.

Examples
--------
>>> import cargen_fe as cf
>>> ph = cf.hip_phantom(4.0)
>>> jc = cf.generate_cartilage(ph.head, ph.socket)
>>> round(jc.head_measures.max_thickness, 1) > 0
True
"""

from __future__ import annotations

from ._version import __version__
from .batch import BatchOptions, Cohort, CohortError, load_cohort, run_batch
from .bones.adapt import AdaptReport, adapt_bones
from .bones.params import BoneMeshParams
from .bones.read import JointBones, read_bones
from .cartilage.bone_repair import JointRepair, repair_joint_bones
from .cartilage.checks import GapChecks, gap_checks
from .cartilage.gap import GapCartilage, generate_gap_cartilage
from .cartilage.generate import (
    GapResult,
    JointCartilage,
    gap_layer_cartilage,
    generate_cartilage,
    with_gap_layer,
)
from .cartilage.joint_space import JointSpace
from .cartilage.measures import CartilageMeasures, GapMeasures, gap_measures
from .cartilage.model import Cartilage
from .cartilage.params import (
    CartilageParams,
    GapParams,
    HeadParams,
    InterfaceParams,
    JointSpaceParams,
    PubicParams,
    RepairParams,
    SacroiliacParams,
    SocketParams,
    ThicknessParams,
    load_params,
)
from .cartilage.store import read_cartilage_dir, write_cartilage_dir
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
from .febio.progress import ProgressReader, SolveProgress
from .febio.reader import read_feb_parts
from .febio.runner import RunResult, run_febio
from .febio.scenario import Scenario, load_scenario, scenario_for_joint
from .febio.validate import validate_feb
from .febio.writer import FebWriteResult, RigidMotion, write_feb
from .febio.xplt import PlotFile, read_xplt
from .io import read_surface, write_surface
from .joints import HIP, JOINTS, SHOULDER, GapLayer, Joint, Side, get_joint
from .layout import Layout, gap_layout, joint_layout
from .meshing.joint import JointMesh, MeshOptions, layer_part, mesh_joint
from .meshing.quality import QualityReport, QualityThresholds, quality_report
from .part import Part
from .phantom import (
    GapPhantom,
    HipPhantom,
    ShoulderPhantom,
    gap_phantom,
    hip_phantom,
    sacrum_phantom,
    shoulder_phantom,
)
from .pipeline import Changes, PipelineOptions, PipelineResult, run_pipeline, with_values
from .results.contact import ContactSmoothness, contact_smoothness, nodal_pressure
from .results.locate import load_results
from .results.summary import ResultsSummary
from .stages import (
    BonesOptions,
    CartilageOptions,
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
    # joints and their models
    "Joint", "Side", "GapLayer", "HIP", "SHOULDER", "JOINTS", "get_joint", "Layout",
    "joint_layout", "gap_layout",
    # values between the stages
    "Surface", "JointBones", "Cartilage", "GapCartilage", "JointCartilage", "GapResult",
    "CartilageMeasures", "GapMeasures", "GapChecks", "JointSpace", "JointRepair",
    "AdaptReport", "Part", "JointMesh", "QualityReport", "Scenario", "FebWriteResult",
    "RunResult", "PlotFile", "ResultsSummary", "StageOutput", "PipelineResult",
    # settings
    "CartilageParams", "HeadParams", "SocketParams", "ThicknessParams", "JointSpaceParams",
    "RepairParams", "InterfaceParams", "GapParams", "SacroiliacParams", "PubicParams",
    "BoneMeshParams", "MeshOptions", "QualityThresholds", "RigidMotion", "BonesOptions",
    "CartilageOptions", "GapOptions", "SolveOptions", "PipelineOptions", "Changes",
    "BatchOptions", "override", "with_values", "load_params", "load_scenario",
    "scenario_for_joint", "Cohort", "load_cohort",
    # functions
    "read_surface", "write_surface", "clean_surface", "read_bones", "adapt_bones",
    "hip_phantom", "HipPhantom", "gap_phantom", "GapPhantom", "sacrum_phantom",
    "shoulder_phantom", "ShoulderPhantom",
    "generate_cartilage", "with_gap_layer", "generate_gap_cartilage", "gap_layer_cartilage",
    "gap_checks", "gap_measures", "repair_joint_bones", "write_cartilage_dir",
    "read_cartilage_dir", "mesh_joint", "layer_part", "quality_report", "write_feb",
    "validate_feb", "read_feb_parts", "run_febio", "read_xplt", "load_results",
    "bones_stage", "cartilage_stage", "gap_stage", "mesh_stage", "feb_stage", "solve_stage",
    "report_stage", "run_pipeline", "run_batch",
    # solve progress and contact-pressure smoothness
    "SolveProgress", "ProgressReader", "ContactSmoothness", "contact_smoothness",
    "nodal_pressure",
    # errors
    "CargenError", "InputError", "GeometryError", "CartilageError", "MeshingError",
    "QualityError", "ValidationError", "SolverError", "FebioNotFoundError", "ResultsError",
    "PipelineError", "CohortError",
]
