"""Property-based fuzzing of message conversion (wrench, matrices, key-values, vectors, quaternions).

test_conversions.py fuzzes validated_quaternion and joint_state_arrays; this covers the rest. Every
call either raises the documented error (MessageError / ValueError) or returns exactly the values the
message carries (checked against the message fields and Python's own float parsing).
"""

from __future__ import annotations

import math

import numpy as np
from geometry_msgs.msg import Wrench, WrenchStamped
from hypothesis import given, settings
from hypothesis import strategies as st
from sst_msgs_py.conversions import (
    MessageError,
    array_to_quaternion,
    key_values,
    matrix_to_multiarray,
    multiarray_to_matrix,
    quaternion_to_array,
    vector3_stamped,
    vector3_to_array,
    wrench_to_arrays,
)
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

FUZZ = settings(max_examples=100, deadline=None)
anyf = st.floats(allow_nan=True, allow_infinity=True, width=64)
vec3 = st.lists(anyf, min_size=3, max_size=3)


@FUZZ
@given(vec3, vec3, st.one_of(st.just(math.inf), st.floats(0.0, 1e6)), st.booleans())
def test_wrench_is_refused_with_a_reason_or_read_exactly(f, t, limit, stamped):
    w = Wrench()
    w.force.x, w.force.y, w.force.z = f
    w.torque.x, w.torque.y, w.torque.z = t
    msg = WrenchStamped(wrench=w) if stamped else w
    try:
        force, torque = wrench_to_arrays(msg, limit)
    except MessageError as exc:
        finite = all(math.isfinite(x) for x in (*f, *t))
        assert exc.reason == ("nan" if not finite else "too_large")
        if finite:
            assert max(math.hypot(*f), math.hypot(*t)) > limit * (1 - 1e-12)
        return
    assert force.tolist() == list(f) and torque.tolist() == list(t)
    assert all(math.isfinite(x) for x in (*f, *t))
    assert max(math.hypot(*f), math.hypot(*t)) <= limit * (1 + 1e-12)


@FUZZ
@given(st.integers(1, 6), st.integers(1, 6), st.data())
def test_matrix_roundtrip_is_exact(rows, cols, data):
    M = np.array(data.draw(st.lists(anyf, min_size=rows * cols, max_size=rows * cols))).reshape(rows, cols)
    back = multiarray_to_matrix(matrix_to_multiarray(M))
    assert back.shape == (rows, cols)
    assert np.array_equal(back, M, equal_nan=True)


dims = st.lists(st.tuples(st.integers(0, 8), st.integers(0, 80)), min_size=0, max_size=3)


@FUZZ
@given(dims, st.integers(0, 10), st.lists(st.floats(-1e3, 1e3), max_size=40))
def test_arbitrary_layout_is_refused_or_read_consistently(layout, offset, values):
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label=f"d{k}", size=s, stride=st_) for k, (s, st_) in enumerate(layout)]
    msg.layout.data_offset = offset
    msg.data = values
    try:
        M = multiarray_to_matrix(msg)
    except MessageError as exc:
        assert exc.reason == "bad_layout"
        return
    rows, cols = layout[0][0], layout[1][0]
    assert len(layout) == 2 and M.shape == (rows, cols)
    assert M.reshape(-1).tolist() == list(values[offset:offset + rows * cols])


@FUZZ
@given(st.dictionaries(st.text(min_size=1, max_size=8), st.one_of(
    anyf, st.integers(-10**6, 10**6), st.booleans(), st.text(max_size=10), st.lists(anyf, max_size=5))))
def test_key_values_keep_full_precision(values):
    kv = key_values(values)
    assert [k.key for k in kv] == list(values)
    for k in kv:
        v = values[k.key]
        if isinstance(v, bool):
            assert k.value == str(v)
        elif isinstance(v, float):
            parsed = float(k.value)
            assert parsed == v or (math.isnan(parsed) and math.isnan(v))
        elif isinstance(v, list):
            parts = k.value.split(", ") if v else [""]
            assert len(parts) == max(1, len(v))
            for p, x in zip(parts, v):
                assert float(p) == x or (math.isnan(float(p)) and math.isnan(x))


@FUZZ
@given(st.lists(anyf, min_size=4, max_size=4), vec3)
def test_vector_and_quaternion_fields_are_copied_exactly(q, v):
    qa = quaternion_to_array(array_to_quaternion(q))
    assert np.array_equal(qa, np.array(q), equal_nan=True)
    m = vector3_stamped(v, "sst_base")
    assert np.array_equal(vector3_to_array(m.vector), np.array(v), equal_nan=True)
    assert m.header.frame_id == "sst_base"
