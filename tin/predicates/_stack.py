"""numba plumbing shared by the exact paths: stack buffers, pointer offsets, signatures.

The exact paths never allocate on the heap. Their scratch space is fixed-size stack slots
made by :func:`_make_stack_buffer` (an ``alloca`` intrinsic) and handed to the expansion
and big-integer routines as raw ``CPointer`` s; :data:`_ptr_add` offsets such a pointer.
A buffer's pointer is valid only inside the njit function that called the buffer
intrinsic (and the functions it calls); it must never be returned or stored.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from typing import Any, cast

import llvmlite.binding as llvm
import numba
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

_F8 = types.float64
_I8 = types.int64
_FP = types.CPointer(types.float64)  # pointer to float64 (an expansion buffer)
_IP = types.CPointer(types.int64)  # pointer to int64 (big-integer limbs)
_O2_SIG = _F8(_F8, _F8, _F8, _F8, _F8, _F8)  # orient2d(ax, ay, bx, by, cx, cy)
_IC_SIG = _F8(_F8, _F8, _F8, _F8, _F8, _F8, _F8, _F8)  # incircle(ax, ay, bx, by, cx, cy, dx, dy)

_jit = numba.njit(cache=True)

# numba's stubs give an intrinsic the signature of its typing function (typingctx
# included, returning Never); the casts below type the handles as what njit code calls.
_StackBuffer = Callable[[], Any]


def _make_stack_buffer(n: int, dtype: types.Type = types.float64) -> _StackBuffer:
    """An intrinsic returning a pointer to ``n`` elements of ``dtype`` on the stack.

    The alloca is emitted in the entry block of the function being compiled, so it is a
    static stack slot (no per-call cost, no heap).
    """

    def _stack_buffer(typingctx: Any) -> tuple[Any, Callable[..., Any]]:
        sig = types.CPointer(dtype)()

        def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
            return cgutils.alloca_once(builder, context.get_data_type(dtype), size=n)

        return sig, codegen

    return cast(_StackBuffer, intrinsic(_stack_buffer))


def _ptr_add_typing(typingctx: Any, ptr: Any, offset: Any) -> tuple[Any, Callable[..., Any]] | None:
    """ptr + offset (in elements) for a CPointer."""
    if not isinstance(ptr, types.CPointer) or not isinstance(offset, types.Integer):
        return None
    sig = ptr(ptr, types.intp)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        return builder.gep(args[0], [args[1]])

    return sig, codegen


_ptr_add = cast(Callable[[Any, int], Any], intrinsic(_ptr_add_typing))


def _external_call(name: str, sig: Any, func: Callable[..., Any]) -> Callable[..., Any]:
    """``func`` compiled once as a C function named ``name``, and an intrinsic calling it.

    njit code that calls the intrinsic holds only a call by name: numba neither compiles
    ``func`` into it nor links ``func``'s code (and everything it calls) into its module,
    so each such caller compiles in a fraction of the time. The name is bound to the C
    function's address (``llvm.add_symbol``) when this module is imported, before any
    kernel that uses it is compiled or loaded from numba's cache (which keeps the call by
    name, never an address). ``sig``: the float64 signature, no exceptions raised.
    """
    compiled = numba.cfunc(sig, cache=True)(func)
    llvm.add_symbol(name, compiled.address)
    n_args = len(sig.args)

    def codegen(context: Any, builder: Any, signature: Any, values: Any) -> Any:
        fnty = ir.FunctionType(ir.DoubleType(), [ir.DoubleType()] * n_args)
        return builder.call(cgutils.get_or_insert_function(builder.module, fnty, name), values)

    def typing(typingctx: Any, *args: Any) -> tuple[Any, Callable[..., Any]]:
        return sig, codegen

    # numba reads the arity from the signature (it cannot lower *args): spell it out
    keyword = inspect.Parameter.POSITIONAL_OR_KEYWORD
    names = ["typingctx", *(f"x{k}" for k in range(n_args))]
    typing.__signature__ = inspect.Signature(  # type: ignore[attr-defined]  # read by numba
        [inspect.Parameter(name, keyword) for name in names]
    )
    return cast(Callable[..., Any], intrinsic(typing))
