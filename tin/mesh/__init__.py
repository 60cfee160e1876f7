"""The lifted mesh: the frozen 2.5D mesh contract below the TIN facade.

* :mod:`tin.mesh.lifted` — :class:`LiftedMesh` (x, y, z, triangles, neighbours, the
  frame; cached gradients, edge lengths, adjacency; location, queries, the exact scan);
* :mod:`tin.mesh.frame` — :class:`LocalFrame`: local origin and power-of-two scales;
* :mod:`tin.mesh.gradients` — the one plane-gradient formula every part shares;
* :mod:`tin.mesh.scan` — the exact raster scan: which triangle owns each cell centre;
* ``_canonical``, ``_numbering`` — the canonical order of a mesh (kernels).

:mod:`tin.interpolate`, :mod:`tin.analysis` and :mod:`tin.tiling` read meshes through
this package only; the :class:`tin.TIN` builds one and delegates to them.
"""

from __future__ import annotations

from tin.mesh.frame import LocalFrame, check_frame, local_frame
from tin.mesh.lifted import LiftedMesh, Queries

__all__ = ["LiftedMesh", "LocalFrame", "Queries", "check_frame", "local_frame"]
