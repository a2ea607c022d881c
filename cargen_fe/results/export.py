"""Export plot-file states as VTU for ParaView (through meshio), with a ``.pvd`` time series.

Per state ``k`` two files: ``<stem>_<k>.vtu`` holds every domain (reference coordinates;
nodal variables such as ``displacement`` as point data, for ParaView's *Warp By Vector*;
element variables as cell data, stress as a 6-component symmetric tensor xx, yy, zz, xy,
yz, xz plus ``von_mises``; ``domain_id``), and ``<stem>_surfaces_<k>.vtu`` the surfaces
with face data (``contact pressure``, ...; ``surface_id``). ``<stem>.pvd`` and
``<stem>_surfaces.pvd`` list them with their times. All files are written atomically.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Sequence
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from .._atomic import atomic_path, write_text_atomic
from ..errors import ResultsError
from ..febio.xplt import PlotFile
from .summary import von_mises

__all__ = ["MESHIO_CELLS", "export_vtu"]

logger = logging.getLogger(__name__)

#: FEBio element type -> meshio cell type (node orders agree for these).
MESHIO_CELLS = {"tet4": "tetra", "hex8": "hexahedron", "penta6": "wedge", "pyra5": "pyramid",
                "tet10": "tetra10", "hex20": "hexahedron20", "tri3": "triangle",
                "quad4": "quad"}


def _name(var: str) -> str:
    return var.replace(" ", "_")


def _pvd(entries: list[tuple[float, str]]) -> str:
    rows = "\n".join(f'    <DataSet timestep="{t:.9g}" group="" part="0" file={quoteattr(f)}/>'
                     for t, f in entries)
    return ('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1" '
            f'byte_order="LittleEndian">\n  <Collection>\n{rows}\n  </Collection>\n'
            '</VTKFile>\n')


def export_vtu(plot: PlotFile, outdir: str | os.PathLike[str], stem: str, *,
               states: Sequence[int] | None = None, surfaces: bool = True) -> list[Path]:
    """Write states of ``plot`` as VTU files plus ``.pvd`` collections.

    Parameters
    ----------
    plot : PlotFile
    outdir : path-like
    stem : str
        File name prefix.
    states : sequence of int, optional
        Indices into ``plot.states`` (default: all).
    surfaces : bool
        Also write the surface series when there is face data.

    Returns
    -------
    list of Path
        The files written (VTUs, then the ``.pvd`` files).
    """
    import meshio

    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    mesh = plot.mesh
    doms = [d for d in mesh.domains if d.cell_type in MESHIO_CELLS]
    skipped = [d.name for d in mesh.domains if d.cell_type not in MESHIO_CELLS]
    if skipped:
        logger.warning("VTU export skips domains of unsupported element types: %s",
                       ", ".join(skipped))
    if not doms:
        raise ResultsError(f"{plot.path}: no domain of an exportable element type")
    cells = [(MESHIO_CELLS[d.cell_type], np.asarray(d.cells)) for d in doms]
    surf_list = [s for s in mesh.surfaces if s.n_faces and (
        np.all(s.nodes_per_face == 3) or np.all(s.nodes_per_face == 4))]
    idx = range(plot.n_states) if states is None else [i % plot.n_states for i in states]
    width = max(4, len(str(plot.n_states)))
    written: list[Path] = []
    vol_entries: list[tuple[float, str]] = []
    surf_entries: list[tuple[float, str]] = []
    for k in idx:
        st = plot.states[k]
        point_data = {_name(n): np.asarray(v, np.float64) for n, v in st.node_data.items()}
        cell_data: dict[str, list[np.ndarray]] = {
            "domain_id": [np.full(d.n_elements, i + 1, np.int32) for i, d in enumerate(doms)],
            "element_id": [np.asarray(d.element_ids, np.int64) for d in doms]}
        for var, per in st.element_data.items():
            blocks = []
            ncomp = None
            for d in doms:
                a = per.get(d.name)
                if a is not None and a.ndim == 2 and a.shape[0] == d.n_elements:
                    ncomp = a.shape[1]
            if ncomp is None:
                continue  # not item-format data
            for d in doms:
                a = per.get(d.name)
                if a is not None and a.ndim == 2 and a.shape == (d.n_elements, ncomp):
                    blocks.append(np.asarray(a, np.float64))
                else:
                    blocks.append(np.full((d.n_elements, ncomp), np.nan))
            cell_data[_name(var)] = [b[:, 0] if ncomp == 1 else b for b in blocks]
            if var == "stress" and ncomp == 6:
                cell_data["von_mises"] = [von_mises(b) for b in blocks]
        vtu = out / f"{stem}_{k:0{width}d}.vtu"
        with atomic_path(vtu) as tmp:
            meshio.write(tmp, meshio.Mesh(mesh.nodes, cells, point_data=point_data,
                                          cell_data=cell_data), file_format="vtu")
        written.append(vtu)
        vol_entries.append((st.time, vtu.name))
        if surfaces and st.face_data and surf_list:
            sp = _surface_vtu(plot, k, surf_list, out / f"{stem}_surfaces_{k:0{width}d}.vtu")
            if sp is not None:
                written.append(sp)
                surf_entries.append((st.time, sp.name))
    written.append(write_text_atomic(out / f"{stem}.pvd", _pvd(vol_entries)))
    if surf_entries:
        written.append(write_text_atomic(out / f"{stem}_surfaces.pvd", _pvd(surf_entries)))
    return written


def _surface_vtu(plot: PlotFile, k: int, surfs, path: Path) -> Path | None:
    import meshio

    st = plot.states[k]
    cells = []
    for s in surfs:
        n = int(s.nodes_per_face[0])
        cells.append(("triangle" if n == 3 else "quad", np.asarray(s.faces[:, :n])))
    cell_data: dict[str, list[np.ndarray]] = {
        "surface_id": [np.full(s.n_faces, s.surface_id, np.int32) for s in surfs]}
    for var, per in st.face_data.items():
        blocks: list[np.ndarray | None] = []
        any_item = False
        for s in surfs:
            a = per.get(s.name)
            if a is not None and a.ndim == 2 and a.shape[0] == s.n_faces:
                blocks.append(np.asarray(a[:, 0] if a.shape[1] == 1 else a, np.float64))
                any_item = True
            elif a is not None and a.ndim == 1 and a.size == 1:  # region value: broadcast
                blocks.append(np.full(s.n_faces, float(a[0])))
            else:
                blocks.append(None)
        if not any_item and all(b is None for b in blocks):
            continue
        shapes = {b.shape[1:] for b in blocks if b is not None}
        if len(shapes) != 1:
            continue
        tail = shapes.pop()
        cell_data[_name(var)] = [b if b is not None else np.full((s.n_faces, *tail), np.nan)
                                 for b, s in zip(blocks, surfs, strict=True)]
    point_data = {_name(n): np.asarray(v, np.float64) for n, v in st.node_data.items()}
    with atomic_path(path) as tmp:
        meshio.write(tmp, meshio.Mesh(plot.mesh.nodes, cells, point_data=point_data,
                                      cell_data=cell_data), file_format="vtu")
    return path
