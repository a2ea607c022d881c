"""Reading and writing surfaces (meshio at the edge), with unit handling.

Everything past this module sees only :class:`~cargen_fe.surface.Surface` in millimetres.
"""

from __future__ import annotations

import logging
import os
import warnings
from pathlib import Path

import numpy as np

from ._atomic import atomic_path
from .cleaning import CleanReport, clean_surface
from .errors import InputError
from .surface import Surface

__all__ = ["read_surface", "read_raw_surface", "write_surface", "UNIT_SCALE"]

log = logging.getLogger(__name__)

#: Factor that converts each accepted unit to millimetres.
UNIT_SCALE = {"mm": 1.0, "cm": 10.0, "m": 1000.0}

#: A bone whose bounding-box diagonal is below this (in file units) is taken to be in metres.
METRE_GUESS_EXTENT = 1.0


def _read_binary_stl(path: Path) -> tuple[np.ndarray, np.ndarray] | None:
    """Fast path for binary STL; None when the file is not binary STL (ASCII, other)."""
    size = path.stat().st_size
    if size < 84:
        return None
    with open(path, "rb") as fh:
        head = fh.read(84)
        n = int(np.frombuffer(head[80:84], dtype="<u4")[0])
        if size != 84 + 50 * n:
            if head[:5].lower() == b"solid":
                return None  # ASCII
            if size < 84 + 50 * n:
                raise InputError(f"{path}: truncated binary STL: the header announces {n} "
                                 f"triangles ({84 + 50 * n} bytes) but the file has {size} "
                                 "bytes")
            return None
        dt = np.dtype([("n", "<f4", (3,)), ("v", "<f4", (3, 3)), ("a", "<u2")])
        data = np.frombuffer(fh.read(50 * n), dtype=dt, count=n)
    if n == 0:
        raise InputError(f"{path}: the STL holds no triangles")
    v = np.ascontiguousarray(data["v"].reshape(-1, 3))
    # merge bit-identical corners (STL stores each triangle's corners separately)
    key = v.view(np.uint32).reshape(-1, 3)
    order = np.lexsort((key[:, 2], key[:, 1], key[:, 0]))
    ks = key[order]
    new = np.r_[True, np.any(ks[1:] != ks[:-1], axis=1)]
    label_sorted = np.cumsum(new) - 1
    inverse = np.empty(len(v), dtype=np.int64)
    inverse[order] = label_sorted
    points = v[order][new].astype(np.float64)
    return points, inverse.reshape(-1, 3)


def read_raw_surface(path: str | os.PathLike[str]) -> tuple[np.ndarray, np.ndarray]:
    """Read the points and triangles of any surface file meshio reads.

    Returns
    -------
    points : (n, 3) float
    faces : (m, 3) int

    Raises
    ------
    InputError
        Missing, empty, unreadable or non-triangle files, with the file named.
    """
    path = Path(path)
    if not path.exists():
        raise InputError(f"{path}: file not found")
    if path.is_dir():
        raise InputError(f"{path}: is a folder, expected a surface mesh file")
    if path.stat().st_size == 0:
        raise InputError(f"{path}: file is empty")
    if path.suffix.lower() == ".stl":
        fast = _read_binary_stl(path)
        if fast is not None:
            points, faces = fast
            if not np.all(np.isfinite(points)):
                bad = int(np.count_nonzero(~np.isfinite(points).all(axis=1)))
                raise InputError(f"{path}: {bad} vertices have NaN or infinite coordinates")
            return points, faces
    import meshio

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            mesh = meshio.read(path)
    except meshio.ReadError as exc:
        raise InputError(f"{path}: not a mesh file meshio can read ({exc})") from None
    except Exception as exc:  # meshio raises many kinds on truncated or garbled input
        raise InputError(
            f"{path}: could not be read as a mesh ({type(exc).__name__}: {exc})"
        ) from None
    points = np.asarray(mesh.points, dtype=np.float64)
    if points.ndim != 2 or points.shape[0] == 0:
        raise InputError(f"{path}: the file holds no vertices")
    if points.shape[1] == 2:
        raise InputError(f"{path}: the mesh is 2-D; a 3-D bone surface is needed")
    tris = [np.asarray(c.data) for c in mesh.cells if c.type == "triangle"]
    quads = [np.asarray(c.data) for c in mesh.cells if c.type == "quad"]
    others = sorted({c.type for c in mesh.cells} - {"triangle", "quad", "vertex", "line"})
    if quads:  # split quads, a common export from some tools
        q = np.concatenate(quads)
        tris.append(np.concatenate([q[:, [0, 1, 2]], q[:, [0, 2, 3]]]))
    if not tris:
        kinds = ", ".join(sorted({c.type for c in mesh.cells})) or "none"
        raise InputError(f"{path}: no triangle cells (cells found: {kinds}); "
                         "a triangulated surface is needed")
    if others:
        raise InputError(f"{path}: holds non-surface cells ({', '.join(others)}); "
                         "give the bone's surface triangulation only")
    faces = np.concatenate(tris).astype(np.int64)
    if not np.all(np.isfinite(points)):
        bad = int(np.count_nonzero(~np.isfinite(points).all(axis=1)))
        raise InputError(f"{path}: {bad} vertices have NaN or infinite coordinates")
    if faces.size and (faces.min() < 0 or faces.max() >= len(points)):
        raise InputError(f"{path}: faces reference vertex {int(faces.max())} but the mesh has "
                         f"{len(points)} vertices")
    return points, faces


def _decide_scale(path: Path, points: np.ndarray, units: str) -> float:
    if units not in {"auto", *UNIT_SCALE}:
        raise InputError(f"unknown units {units!r}; use one of auto, mm, cm, m")
    extent = float(np.linalg.norm(points.max(axis=0) - points.min(axis=0)))
    if units == "auto":
        if extent < METRE_GUESS_EXTENT:
            log.warning("%s: extent %.4g is below %g, so the file is taken to be in metres "
                        "and converted to mm (pass --units mm to refuse the conversion)",
                        path, extent, METRE_GUESS_EXTENT)
            return UNIT_SCALE["m"]
        return 1.0
    scale = UNIT_SCALE[units]
    if units == "mm" and extent < METRE_GUESS_EXTENT:
        raise InputError(f"{path}: extent {extent:.4g} mm is far too small for a bone; "
                         "the file looks like metres (use --units m)")
    return scale


def read_surface(path: str | os.PathLike[str], units: str = "auto", *, name: str | None = None,
                 repair_slivers: bool = True) -> tuple[Surface, CleanReport]:
    """Read a bone surface, convert it to mm, and clean it.

    Parameters
    ----------
    path : path-like
        Any surface format meshio reads (STL, OBJ, PLY, OFF, VTK, VTU, ...).
    units : {"auto", "mm", "cm", "m"}
        Units of the file. ``"auto"`` converts from metres (with a warning) when the bone's
        extent is below 1.
    name : str, optional
        Label for messages; defaults to the file name.
    repair_slivers : bool
        Collapse needle and flip cap triangles (see :func:`~cargen_fe.cleaning.clean_surface`).

    Returns
    -------
    surface : Surface
        Closed, edge-manifold, outward-oriented surface in mm.
    report : CleanReport
        What cleaning changed.
    """
    path = Path(path)
    points, faces = read_raw_surface(path)
    scale = _decide_scale(path, points, units)
    surface, report = clean_surface(points * scale, faces, name=name or path.name,
                                    repair_slivers=repair_slivers)
    if scale != 1.0:
        report = report.with_note(f"converted from {units if units != 'auto' else 'm'} to mm "
                                  f"(x{scale:g})")
    return surface, report


def write_surface(path: str | os.PathLike[str], surface: Surface) -> Path:
    """Write a surface atomically; the format follows the suffix (STL binary for ``.stl``)."""
    import meshio

    path = Path(path)
    faces = np.asarray(surface.faces)
    if path.suffix.lower() == ".ply" and (faces.size == 0 or faces.max() < 2**31 - 1):
        faces = faces.astype(np.int32)  # PLY has no 64-bit integers
    mesh = meshio.Mesh(np.asarray(surface.points), [("triangle", faces)])
    with atomic_path(path) as tmp:
        kw = {"binary": True} if path.suffix.lower() == ".stl" else {}
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            meshio.write(tmp, mesh, **kw)
    return path
