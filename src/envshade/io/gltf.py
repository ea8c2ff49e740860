"""glTF 2.0 (.gltf, .glb) meshes through trimesh: every mesh primitive, node transforms baked."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..errors import EnvshadeError
from ..geom import Mesh
from .textfiles import require_file

__all__ = ["read_gltf", "gltf_uris"]


def gltf_uris(path: str | os.PathLike[str]) -> list[tuple[str, str]]:
    """(section, uri) of the external ``buffers`` and ``images`` a .gltf names (``data:`` URIs
    left out); [] for a file that cannot be read as JSON (:func:`read_gltf` reports it)."""
    import json

    try:
        doc = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError, RecursionError):
        return []
    out = []
    for section in ("buffers", "images"):
        items = doc.get(section) if isinstance(doc, dict) else None
        for item in items if isinstance(items, list) else []:
            uri = item.get("uri") if isinstance(item, dict) else None
            if isinstance(uri, str) and not uri.startswith("data:"):
                out.append((section, uri))
    return out


def read_gltf(path: str | os.PathLike[str]) -> Mesh:
    """Read a .gltf/.glb file as one triangle Mesh (the scene graph flattened by trimesh).

    trimesh (well kept, already a test peer) parses accessors, buffers and node transforms;
    the file's vertex normals are kept (trimesh computes them when absent).
    """
    import trimesh

    p = Path(path)
    require_file(p)
    try:
        tm = trimesh.load(str(p), force="mesh", process=False)
    except Exception as exc:  # trimesh raises many types for malformed files
        raise EnvshadeError(f"{p}: not a readable glTF file ({exc})") from exc
    if not isinstance(tm, trimesh.Trimesh) or len(tm.faces) == 0:
        raise EnvshadeError(f"{p}: the glTF file holds no triangle mesh")
    v = np.asarray(tm.vertices, np.float64)
    f = np.asarray(tm.faces, np.int64)
    nrm = np.asarray(tm.vertex_normals, np.float64)  # the file's normals, else computed
    return Mesh(v, f, normals=nrm)
