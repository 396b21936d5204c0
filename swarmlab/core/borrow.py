"""Borrowed views for the episode kernel's tick loop, the noalias mark of its kernels, and their
vector width.

numba reference-counts every array a compiled function receives: an atomic increment on entry and a
decrement on exit of each call, unless its optimiser can prove them redundant, which it cannot
across calls into other compiled functions. The tick loop calls each component once per tick with
a dozen arrays, so at N = 10 those atomics took about a quarter of the episode. `borrow` returns
the same array (or tuple of arrays, nested) with no reference count attached: the same memory,
shape and strides, with a null meminfo, for which numba's reference counting is a no-op.

A borrowed view does not keep its memory alive. The kernel borrows only what it owns for longer
than every use: its arguments (held by the caller) and the per-group arrays it keeps alive past the
tick loop (`keep`).

`NOALIAS` (``{"noalias": True}``, or ``{}`` on a numba without the flag) marks a compiled
function's array arguments noalias for LLVM, the flag numba's parallel loops set on kernels
they prove alias-free. Without it LLVM checks at run time, before each vectorised loop, that no
written array overlaps another argument, and keeps reloading arrays after every store. The
functions marked with it (the episode's physics, the built-in controllers' `act`, the lockstep
processor) never get an array they write that shares memory with another argument, and return
none they were given; the results are the same either way.

`wide_vectors()`, called at the top of a compiled function, lets LLVM vectorise that function's
loops with 512-bit registers where the CPU has AVX-512. LLVM prefers 256 bits on Intel cores (a
wide loop used to slow the clock); the lockstep processor's lane loops ran 12-21 % faster at 512
(then 8 int64 lanes a register), while the episode's physics ran about 5 % slower, so only the functions
that call it get it. A CPU without AVX-512 vectorises as wide as it can; results are identical.

`claim(counter)` adds 1 to `counter[0]` atomically and returns the value before: the episode
kernel's threads take its groups one at a time from one shared counter (swarmlab.core.episode).

`shl32(x, s)` and `ashr32(x, s)` shift int32 values as int32 instructions (s in 0 .. 31). numba
computes on int64 whatever its operands, and LLVM cannot narrow a shift back (nor an index it
widened), so a loop of int32 lanes that shifts fell back to 8 lanes a vector and 64-bit gathers.
"""
from __future__ import annotations

from numba import types
from numba.core import cgutils
from numba.extending import intrinsic


def _borrowed(context, builder, ty, value):
    if isinstance(ty, types.Array):
        return builder.insert_value(value, cgutils.get_null_value(value.type.elements[0]), 0)
    if isinstance(ty, types.BaseTuple):
        for k, item in enumerate(ty.types):
            value = builder.insert_value(value, _borrowed(context, builder, item, builder.extract_value(value, k)), k)
        return value
    context.nrt.incref(builder, ty, value)  # anything else (a list, a jitclass): an ordinary new reference
    return value


@intrinsic
def borrow(typingctx, value):
    """`value` with its arrays (alone or in tuples, nested) borrowed: no reference count attached.
    Other members are returned as they are, as ordinary references."""
    def codegen(context, builder, signature, args):
        return _borrowed(context, builder, signature.args[0], args[0])
    return value(value), codegen


@intrinsic
def borrow_item(typingctx, items, k):
    """`borrow(items[k])` for a list `items`, without the reference counts of taking the item
    out of the list first (one atomic per array it holds). No bounds check: 0 <= k < len(items)."""
    def codegen(context, builder, signature, args):
        from numba.cpython.listobj import ListInstance

        item = ListInstance(context, builder, signature.args[0], args[0]).getitem(args[1])
        return _borrowed(context, builder, signature.return_type, item)
    if not isinstance(items, types.List):
        return None
    return items.dtype(items, k), codegen


@intrinsic
def keep(typingctx, value):
    """A use of `value` here: it stays alive (its owner's reference held) up to this point."""
    def codegen(context, builder, signature, args):
        return context.get_dummy_value()
    return types.none(value), codegen


def _noalias() -> dict:
    try:
        from numba.core import compiler, cpu, options

        if not hasattr(compiler.Flags, "noalias"):
            return {}
        if not hasattr(cpu.CPUTargetOptions, "noalias"):
            cpu.CPUTargetOptions.noalias = options.TargetOptions.Mapping("noalias")
        return {"noalias": True}
    except (ImportError, AttributeError, TypeError):
        return {}


NOALIAS = _noalias()


@intrinsic
def wide_vectors(typingctx):
    """Mark the calling function "prefer-vector-width"="512" (LLVM's own attribute; see above)."""
    def codegen(context, builder, signature, args):
        # llvmlite's attribute set knows only flag attributes; the key="value" form is added as it is printed
        set.add(builder.function.attributes, '"prefer-vector-width"="512"')
        return context.get_dummy_value()
    return types.none(), codegen


@intrinsic
def llvm_inline(typingctx):
    """Mark the calling function alwaysinline for LLVM: compiled on its own (numba's IR inliner,
    which copies a function into every caller before typing, is not involved), and inlined into
    each compiled caller by LLVM when their modules are linked."""
    def codegen(context, builder, signature, args):
        builder.function.attributes.add("alwaysinline")
        return context.get_dummy_value()
    return types.none(), codegen


@intrinsic
def claim(typingctx, counter):
    """counter[0] += 1 as one atomic step; returns the value before. `counter`: an int64 array."""
    if not (isinstance(counter, types.Array) and counter.dtype == types.int64):
        return None

    def codegen(context, builder, signature, args):
        data = context.make_array(signature.args[0])(context, builder, args[0]).data
        return builder.atomic_rmw("add", data, context.get_constant(types.int64, 1), "monotonic")
    return types.int64(counter), codegen


def _int32_op(name):
    def op(typingctx, x, s):
        if x != types.int32 or s != types.int32:
            return None  # int32 operands only: numba then reports the types it got

        def codegen(context, builder, signature, args):
            return getattr(builder, name)(args[0], args[1])
        return types.int32(types.int32, types.int32), codegen
    op.__name__ = op.__qualname__ = f"{name}32"
    return intrinsic(op)


shl32 = _int32_op("shl")  # x << s
ashr32 = _int32_op("ashr")  # x >> s, the sign kept
