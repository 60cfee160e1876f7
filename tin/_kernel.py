"""PROVISIONAL scipy-backed stand-in, being replaced by the numba kernel. Do not rely on internals."""
from types import SimpleNamespace
import numpy as np


def delaunay(xy, dag, seed, existing):
    from scipy.spatial import Delaunay
    n = xy.shape[0]
    _, first, inv = np.unique(xy, axis=0, return_index=True, return_inverse=True)
    inv = inv.ravel()
    # first occurrence per group
    order = np.lexsort((np.arange(n), inv))
    firsts = np.full(first.shape[0], -1, np.int64)
    grp = inv[order]
    starts = np.r_[True, grp[1:] != grp[:-1]]
    firsts[grp[starts]] = order[starts]
    dup = firsts[inv].astype(np.int32)
    keep = np.flatnonzero(dup == np.arange(n))
    try:
        d = Delaunay(xy[keep])
    except Exception:
        return SimpleNamespace(triangles=np.zeros((0, 3), np.int32), neighbors=np.zeros((0, 3), np.int32),
                               duplicates=dup, stats={})
    t = keep[d.simplices].astype(np.int32)
    nb = d.neighbors.astype(np.int32)
    p = xy
    o = (p[t[:, 1], 0] - p[t[:, 0], 0]) * (p[t[:, 2], 1] - p[t[:, 0], 1]) - (p[t[:, 1], 1] - p[t[:, 0], 1]) * (p[t[:, 2], 0] - p[t[:, 0], 0])
    cw = o < 0
    t[cw] = t[cw][:, [0, 2, 1]]
    nb[cw] = nb[cw][:, [0, 2, 1]]
    return SimpleNamespace(triangles=t, neighbors=nb, duplicates=dup, stats={"triangles_created": 0, "flips": 0})


def hull_cycle(triangles, neighbors):
    nxt = {}
    for t in range(triangles.shape[0]):
        for k in range(3):
            if neighbors[t, k] < 0:
                nxt[int(triangles[t, (k + 1) % 3])] = int(triangles[t, (k + 2) % 3])
    start = min(nxt)
    out = [start]
    v = nxt[start]
    while v != start:
        out.append(v)
        v = nxt[v]
    return np.array(out, np.int32)


def locate_many(points, triangles, neighbors, qx, qy):
    from matplotlib.tri import Triangulation as MT
    m = MT(points[:, 0], points[:, 1], triangles)
    return m.get_trifinder()(qx, qy).astype(np.int64)
