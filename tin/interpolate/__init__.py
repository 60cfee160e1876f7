"""Interpolation over a lifted mesh: linear, nearest, natural (Sibson), laplace and idw.

* :mod:`tin.interpolate.methods` — :func:`~tin.interpolate.methods.interpolate`, the one
  entry (behind :meth:`tin.TIN.interpolate`);
* :mod:`tin.interpolate.linear` — the facet plane and the nearest vertex (kernels in
  ``_linear``);
* :mod:`tin.interpolate.natural` — Sibson's and Laplace's natural neighbours, without
  changing the mesh (kernels in ``_natural``);
* :mod:`tin.interpolate.idw` — inverse distance weighting on a numba KD-tree (kernels
  in ``_idw``);
* :mod:`tin.interpolate.options` — the method names and the IDW option check (no numba).

Every function takes a :class:`tin.mesh.LiftedMesh` (``tin.TIN.mesh``). This package
imports nothing on its own, so :mod:`tin.interpolate.options` stays cheap.
"""
