"""The history DAG: the seed's point location structure D and its bookkeeping.

Seed step: *the point location structure D* - its leaves are the triangles of the current
triangulation, its inner nodes the triangles destroyed on the way; D starts as a single
leaf for the outer triangle p0 p-1 p-2 (:func:`new_dag`). Each split or flip turns the
leaves of the triangles it destroys into inner nodes pointing at the new leaves
(:func:`_dag_split_triangle`, :func:`_dag_split_edge`, :func:`_dag_flip`). The descent that
uses D is :func:`tin.delaunay._locate._descend_ahead`.

The DAG is the tuple ``dag = (nodes, node_slot, leaf)`` of int32 arrays:

* ``nodes`` - ``NODE_SIZE`` ints per node, one 32-byte record (a descent reads one or
  two cache lines per level), with the fields below (absent ones are -1); the
  children of a node are made together, so their records are adjacent;
* ``node_slot[k]`` - the triangle slot of node k while k is a leaf;
* ``leaf[t]`` - the leaf node of the live triangle in slot t.

A node is one of

* a leaf: no children;
* split in three around the point r that was inserted in it: children (a, b, r),
  (b, c, r), (c, a, r) for its vertices (a, b, c); ``SPLIT_POINT`` holds r;
* split in two by a line (edge split or flip): ``CHILD0`` is the child on the left of
  the separator ``SEP_FROM -> SEP_TO`` or on it, ``CHILD1`` the one on its right.

In walk mode the kernel keeps no DAG: the three arrays are empty (:func:`no_dag`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, cast

import numba as nb
import numpy as np
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from tin.delaunay._mesh import _tri

# Fields of one node record in ``nodes`` (offsets from NODE_SIZE * node).
CHILD0 = 0  # child node ids: -1 on a leaf; CHILD2 is -1 on a node split in two
CHILD1 = 1
CHILD2 = 2
SEP_FROM = 3  # split in two: the separator line SEP_FROM -> SEP_TO (two vertex ids)
SEP_TO = 4
SPLIT_POINT = 3  # split in three: the point inserted in it (shares SEP_FROM's field)
TRI_A = 5  # the node's triangle, CCW (three vertex ids)
TRI_B = 6
TRI_C = 7
NODE_SIZE = 8
FIRST_VERTEX_FIELD = SEP_FROM  # fields SEP_FROM.. hold vertex ids (renumbered with points)

DagArrays = tuple[np.ndarray, np.ndarray, np.ndarray]  # (nodes, node_slot, leaf)
LINE_INTS = 16  # int32s per 64-byte cache line


def _prefetch_typing(typingctx: Any, arr: Any, idx: Any) -> tuple[Any, Callable[..., Any]] | None:
    """``prefetch(arr, i)``: ask the CPU to start loading the cache line of ``arr[i]``
    (of ``arr[i, 0, ...]``, the start of row i, for an array of more dimensions; LLVM's
    ``llvm.prefetch``, a read, kept in all cache levels). A hint only: it reads no
    value and never faults, so an index past the end is harmless."""
    if not isinstance(arr, types.Array) or not isinstance(idx, types.Integer):
        return None
    sig = types.void(arr, types.intp)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        aryty = signature.args[0]
        ary = context.make_array(aryty)(context, builder, args[0])
        zero = context.get_constant(types.intp, 0)
        ptr = cgutils.get_item_pointer(
            context,
            builder,
            aryty,
            ary,
            [args[1]] + [zero] * (aryty.ndim - 1),
            wraparound=False,
            boundscheck=False,
        )
        i8p = ir.IntType(8).as_pointer()
        i32 = ir.IntType(32)
        fnty = ir.FunctionType(ir.VoidType(), [i8p, i32, i32, i32])
        fn = cgutils.get_or_insert_function(builder.module, fnty, "llvm.prefetch.p0")
        builder.call(fn, [builder.bitcast(ptr, i8p), i32(0), i32(3), i32(1)])
        return context.get_dummy_value()

    return sig, codegen


prefetch = cast(Callable[[Any, int], None], intrinsic(_prefetch_typing))


def _line_aligned_empty(size: int) -> np.ndarray:
    """An uninitialised int32 array of ``size`` that starts on a cache line (64 bytes):
    a descent then reads one line per 32-byte record, not two for half of them."""
    buf = np.empty(size + LINE_INTS, np.int32)
    skip = (-buf.ctypes.data % (4 * LINE_INTS)) // 4
    return buf[skip : skip + size]


def new_dag(n_points: int, slot_capacity: int, root_triangle: np.ndarray) -> DagArrays:
    """D for the outer triangle alone: one leaf, node 0 in slot 0 (room for ~9n nodes)."""
    node_capacity = 9 * n_points + 16
    nodes = _line_aligned_empty(NODE_SIZE * node_capacity)  # _new_node writes each record
    nodes[:TRI_A] = -1
    node_slot = np.empty(node_capacity, np.int32)
    leaf = np.empty(slot_capacity, np.int32)
    nodes[TRI_A : TRI_C + 1] = root_triangle
    node_slot[0] = 0
    leaf[0] = 0
    return nodes, node_slot, leaf


def no_dag() -> DagArrays:
    """The empty stand-in for the DAG in walk mode."""
    e = np.empty(0, np.int32)
    return e, e, e


@nb.njit(cache=True)
def _grow_dag(dag, need):
    """``dag`` with ``nodes`` and ``node_slot`` grown to hold ``need`` nodes."""
    nodes, node_slot, leaf = dag
    if need <= node_slot.shape[0]:
        return dag
    cap = max(need, 2 * node_slot.shape[0] + 16)
    grown_nodes = np.full(NODE_SIZE * cap, -1, np.int32)
    grown_slot = np.empty(cap, np.int32)
    k = node_slot.shape[0]
    grown_nodes[: NODE_SIZE * k] = nodes
    grown_slot[:k] = node_slot
    return grown_nodes, grown_slot, leaf


@nb.njit(cache=True)
def _new_node(dag, k, V, t):
    """Record triangle slot t's current vertices as the new leaf k; return k."""
    nodes, node_slot, leaf = dag
    base = NODE_SIZE * k
    for j in range(TRI_A):
        nodes[base + j] = -1
    nodes[base + TRI_A] = V[3 * t]
    nodes[base + TRI_B] = V[3 * t + 1]
    nodes[base + TRI_C] = V[3 * t + 2]
    node_slot[k] = t
    leaf[t] = k
    return k


@nb.njit(cache=True, inline="always")
def _set_separator(nodes, node, left, right, s, t):
    """Make ``node`` split in two by the line s -> t: ``left`` on its left, ``right``."""
    base = NODE_SIZE * node
    nodes[base + CHILD0] = left
    nodes[base + CHILD1] = right
    nodes[base + SEP_FROM] = s
    nodes[base + SEP_TO] = t


@nb.njit(cache=True)
def _dag_split_triangle(dag, n_nodes, V, t, r, n_slots):
    """D after :func:`._insert._split_triangle` split slot t at r (new slots n_slots,
    n_slots + 1): t's leaf gets the three new leaves. Returns the new node count."""
    nodes = dag[0]
    old = dag[2][t]
    for k in range(3):
        slot = t if k == 0 else n_slots + k - 1
        nid = _new_node(dag, n_nodes, V, slot)
        nodes[NODE_SIZE * old + CHILD0 + k] = nid
        n_nodes += 1
    nodes[NODE_SIZE * old + SPLIT_POINT] = r
    return n_nodes


@nb.njit(cache=True)
def _dag_split_edge(dag, n_nodes, V, ta, tb, r, n_slots):
    """D after :func:`._insert._split_edge` split the edge between slots ta and tb at r
    (new slots n_slots beside ta, n_slots + 1 beside tb). Returns the new node count."""
    leaf = dag[2]
    old_a = leaf[ta]
    old_b = leaf[tb]
    na = _new_node(dag, n_nodes, V, ta)
    n3 = _new_node(dag, n_nodes + 1, V, n_slots)
    nb_ = _new_node(dag, n_nodes + 2, V, tb)
    n4 = _new_node(dag, n_nodes + 3, V, n_slots + 1)
    # (r, v, w) lies right of r -> w, (r, u, z) right of r -> z
    _set_separator(dag[0], old_a, na, n3, V[3 * n_slots + 2], r)
    _set_separator(dag[0], old_b, nb_, n4, V[3 * n_slots + 5], r)
    return n_nodes + 4


@nb.njit(cache=True)
def _dag_flip(dag, n_nodes, V, a, b):
    """D after :func:`._insert._flip` flipped the edge of corner a (twin b): both old
    leaves get the two new ones, split by the new edge. Returns the new node count."""
    ta = _tri(a)
    tb = _tri(b)
    leaf = dag[2]
    old_a = leaf[ta]
    old_b = leaf[tb]
    na = _new_node(dag, n_nodes, V, ta)
    nb_ = _new_node(dag, n_nodes + 1, V, tb)
    # (p, q, v) lies left of p -> q; after the flip V[b] = p and V[a] = q
    _set_separator(dag[0], old_a, na, nb_, V[b], V[a])
    _set_separator(dag[0], old_b, na, nb_, V[b], V[a])
    return n_nodes + 2
