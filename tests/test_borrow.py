"""Borrowed views (swarmlab.core.borrow): the same memory without a reference count."""
import numpy as np
import pytest
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic
from numba.typed import List

from swarmlab.core.borrow import borrow, borrow_item, keep


@intrinsic
def _meminfo_address(typingctx, arr):
    """The address of an array's meminfo (0: no reference count attached)."""
    def codegen(context, builder, signature, args):
        return builder.ptrtoint(builder.extract_value(args[0], 0), ir.IntType(64))
    return types.int64(arr), codegen


@njit
def _addresses(n):
    own = np.zeros(n)
    view = borrow(own)
    return _meminfo_address(own), _meminfo_address(view)


@njit
def _write_through(owner):
    view = borrow(owner)
    for i in range(view.shape[0]):
        view[i] = 2.0 * i
    return view.sum()


@njit
def _nested(a, b):
    (x, (y, k), s) = borrow((a, (b, 3), 2.5))
    x[0] = 7.0
    y[1, 1] = 9
    return _meminfo_address(x), _meminfo_address(y), k, s, x.shape[0], y.shape, y.strides


@njit
def _add(view, owner_len):
    total = 0.0
    for i in range(owner_len):
        total += view[i]
    return total


@njit
def _loop(n, reps):
    own = np.arange(n) * 1.0
    view = borrow(own)
    total = 0.0
    for _ in range(reps):
        total += _add(view, n)  # a call per rep, as the tick loop calls the components
    keep(own)
    return total


def test_borrowed_view_has_no_meminfo_and_the_owner_keeps_one():
    owner, view = _addresses(8)
    assert owner != 0 and view == 0


def test_writes_through_a_borrowed_view_reach_the_owner():
    a = np.zeros(5)
    assert _write_through(a) == 20.0
    assert a.tolist() == [0.0, 2.0, 4.0, 6.0, 8.0]


def test_tuples_nested_and_non_contiguous():
    a = np.zeros(4)
    b = np.zeros((4, 6), np.int64)[:, ::2]  # a strided view
    mx, my, k, s, n, shape, strides = _nested(a, b)
    assert (mx, my, k, s, n) == (0, 0, 3, 2.5, 4)
    assert shape == (4, 3) and strides == b.strides
    assert a[0] == 7.0 and b[1, 1] == 9


def test_many_calls_through_a_borrowed_view():
    assert _loop(100, 1000) == 1000 * 4950.0


@njit
def _with_list(reps):
    own = np.zeros(3)
    items = List()
    items.append(1.5)
    total = 0.0
    for _ in range(reps):
        view, kept = borrow((own, items))  # the list stays an ordinary reference
        view[0] += kept[0]
        total += kept[0]
    keep(own)
    return total + own[0] + items[0]


def test_members_that_are_not_arrays_stay_ordinary_references():
    assert _with_list(1000) == 1000 * 1.5 + 1000 * 1.5 + 1.5


@njit
def _list_items(n):
    own = [(np.full(n, float(k)), np.arange(k + 1)) for k in range(3)]
    out = np.zeros(3)
    addresses = np.zeros(3, np.int64)
    for k in range(3):
        a, b = borrow_item(own, k)
        a[0] += 1.0  # writes reach the list's own arrays
        out[k] = a.sum() + b.shape[0]
        addresses[k] = _meminfo_address(a)
    return out, addresses, own[1][0][0]


def test_borrow_item_gives_a_list_items_arrays_without_reference_counts():
    out, addresses, first = _list_items(4)
    np.testing.assert_array_equal(out, [1.0 + 1, 5.0 + 2, 9.0 + 3])
    assert not addresses.any()
    assert first == 2.0


def test_int32_shifts_are_int32_instructions():
    """shl32 / ashr32 shift as int32 does (wrapping left, sign-filling right) and take only int32."""
    import numba as nb

    from swarmlab.core.borrow import ashr32, shl32

    @nb.njit
    def shifts(xs, s):
        out = np.zeros((2, xs.shape[0]), np.int32)
        for i in range(xs.shape[0]):
            out[0, i] = shl32(xs[i], s)
            out[1, i] = ashr32(xs[i], s)
        return out

    xs = np.array([0, 1, -1, 7, -7, 2**30 + 3, -(2**31), 2**31 - 1], np.int32)
    for s in range(32):
        got = shifts(xs, np.int32(s))
        np.testing.assert_array_equal(got[0], (xs.astype(np.int64) << s).astype(np.int32))
        np.testing.assert_array_equal(got[1], xs >> s)
    with pytest.raises(nb.core.errors.TypingError):
        shifts(xs.astype(np.int64), np.int32(1))
