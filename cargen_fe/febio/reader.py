"""Read the mesh of an FEBio 4.0 ``.feb`` back into :class:`~cargen_fe.part.Part` objects.

Each ``Elements`` block becomes a Part named after it. Its points are the ``Nodes`` block of
the same name when there is one (what :func:`~cargen_fe.febio.writer.write_feb` writes, so the
round trip is exact, unused nodes and node order included), else the nodes its elements use,
in id order. Surfaces and node sets named ``<part>_<name>`` go to that part as ``<name>``; a
set without a part prefix goes, under its full name, to the one part that holds all its nodes.
The role is the domain's material name when it is ``bone`` or ``cartilage``, else guessed from
the part name (``cart`` in it: cartilage).
"""

from __future__ import annotations

import logging
import os
from pathlib import Path

import numpy as np

from ..errors import ValidationError
from ..part import Part
from ..topology import CELL_NODES, SUPPORTED_CELL_TYPES
from .febfile import int_rows, number_list, parse_feb, xpath

__all__ = ["read_feb_parts"]

log = logging.getLogger(__name__)


def _ints(text: str | None, what: str) -> np.ndarray:
    try:
        return number_list((text or "").strip(), np.int64)
    except ValueError:
        raise ValidationError(f"{what}: entries must be integers") from None


def _rows(texts: list, width: int, what: str) -> np.ndarray:
    try:
        return int_rows(texts, width)
    except ValueError:
        raise ValidationError(f"{what}: entries must be integers, {width} per row") from None


def _local(gids: np.ndarray, ids: np.ndarray) -> np.ndarray | None:
    """Positions of ``ids`` in the sorted ``gids``, or None when one is missing."""
    if not len(gids):
        return None
    pos = np.clip(np.searchsorted(gids, ids), 0, len(gids) - 1)
    if not np.array_equal(gids[pos], ids):
        return None
    return pos


def read_feb_parts(path: str | os.PathLike[str]) -> list[Part]:
    """Read the parts (mesh, surfaces, node sets) of a FEBio 4.0 file.

    Parameters
    ----------
    path : path
        A ``.feb`` file, for example one written by
        :func:`~cargen_fe.febio.writer.write_feb`.

    Returns
    -------
    list of Part
        One per ``Elements`` block, in file order; points, cells, surfaces and node sets equal
        (bit for bit) those that were written.

    Raises
    ------
    InputError
        The file cannot be read or is not XML.
    ValidationError
        The mesh is inconsistent (elements naming undefined nodes, ...); run
        :func:`~cargen_fe.febio.validate.validate_feb` for the full list.

    Examples
    --------
    >>> parts = read_feb_parts("model.feb")      # doctest: +SKIP
    >>> [p.name for p in parts]                  # doctest: +SKIP
    ['humerus_bone', 'humerus_cart', 'scapula_cart', 'scapula_bone']
    """
    p = Path(path)
    root = parse_feb(p)
    mesh = root.find("Mesh")
    if root.tag != "febio_spec" or mesh is None:
        raise ValidationError(f"{p}: no <febio_spec>/<Mesh> section")

    # nodes
    blocks: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    all_ids, all_xyz = [], []
    for nodes in mesh.findall("Nodes"):
        what = f"{p}: Nodes {nodes.get('name')!r}"
        ids = _rows(xpath("node/@id")(nodes), 1, what).ravel()
        texts = xpath("node/text()")(nodes)
        try:
            xyz = (number_list(",".join(texts), np.float64).reshape(-1, 3) if texts
                   else np.zeros((0, 3)))
        except ValueError:
            raise ValidationError(f"{what}: coordinates must be 'x,y,z' numbers") from None
        if len(xyz) != len(ids):
            raise ValidationError(f"{p}: Nodes {nodes.get('name')!r}: {len(ids)} ids but "
                                  f"{len(xyz)} coordinate triples")
        all_ids.append(ids)
        all_xyz.append(xyz)
        if nodes.get("name"):
            blocks[nodes.get("name")] = (ids, xyz)
    gid = np.concatenate(all_ids) if all_ids else np.zeros(0, dtype=np.int64)
    gxyz = np.concatenate(all_xyz) if all_xyz else np.zeros((0, 3))
    order = np.argsort(gid, kind="stable")
    gid, gxyz = gid[order], gxyz[order]

    # materials and domains -> roles
    mats = {m.get("name"): m for m in root.findall("Material/material")}
    dom_mat = {d.get("name"): d.get("mat") for d in root.findall("MeshDomains/SolidDomain")}

    parts_raw = []
    for el in mesh.findall("Elements"):
        name, etype = el.get("name"), el.get("type")
        if etype not in SUPPORTED_CELL_TYPES:
            raise ValidationError(f"{p}: Elements {name!r}: type {etype!r} not supported "
                                  f"(supported: {', '.join(SUPPORTED_CELL_TYPES)})")
        conn = _rows(xpath("elem/text()")(el), CELL_NODES[etype], f"{p}: Elements {name!r}")
        if name in blocks:
            pids, pxyz = blocks[name]
            if np.any(np.diff(pids) <= 0):
                o = np.argsort(pids, kind="stable")
                pids, pxyz = pids[o], pxyz[o]
        else:
            pids = np.unique(conn)
            pos = _local(gid, pids)
            if pos is None:
                raise ValidationError(f"{p}: Elements {name!r} use node ids no Nodes block "
                                      "defines")
            pxyz = gxyz[pos]
        cells = _local(pids, conn.ravel())
        if cells is None:
            raise ValidationError(f"{p}: Elements {name!r} use nodes outside Nodes {name!r}")
        mat = dom_mat.get(name)
        role = mat if mat in ("bone", "cartilage") else ("cartilage" if "cart" in name
                                                         else "bone")
        if mat is not None and mat not in mats:
            log.debug("%s: domain %s names material %r that is not defined", p, name, mat)
        parts_raw.append({"name": name, "role": role, "ids": pids, "points": pxyz,
                          "cells": cells.reshape(conn.shape), "cell_type": etype,
                          "surfaces": {}, "node_sets": {}})

    def owner(setname: str, ids: np.ndarray) -> tuple[dict, str, np.ndarray] | None:
        best = None
        for pr in parts_raw:
            if setname.startswith(pr["name"] + "_") and (
                    best is None or len(pr["name"]) > len(best["name"])):
                best = pr
        if best is not None:
            loc = _local(best["ids"], ids)
            if loc is not None:
                return best, setname[len(best["name"]) + 1:], loc
        hits = []
        for pr in parts_raw:
            loc = _local(pr["ids"], ids)
            if loc is not None:
                hits.append((pr, loc))
        if len(hits) == 1:
            return hits[0][0], setname, hits[0][1]
        return None

    for s in mesh.findall("Surface"):
        name = s.get("name")
        kids = [f for f in s if isinstance(f.tag, str)]
        if any(f.tag != "tri3" for f in kids):
            log.warning("%s: surface %s has non-triangle facets; not read", p, name)
            continue
        tris = _rows(xpath("tri3/text()")(s), 3, f"{p}: surface {name!r}")
        hit = owner(name, tris.ravel())
        if hit is None:
            log.warning("%s: surface %s spans several parts; not read", p, name)
            continue
        pr, key, loc = hit
        pr["surfaces"][key] = loc.reshape(-1, 3)
    for ns in mesh.findall("NodeSet"):
        name = ns.get("name")
        ids = _ints(ns.text, f"{p}: NodeSet {name!r}")
        hit = owner(name, ids)
        if hit is None:
            log.warning("%s: node set %s spans several parts; not read", p, name)
            continue
        pr, key, loc = hit
        pr["node_sets"][key] = loc

    return [Part(pr["name"], pr["role"], pr["points"], pr["cells"], pr["cell_type"],
                 pr["surfaces"], pr["node_sets"]) for pr in parts_raw]
