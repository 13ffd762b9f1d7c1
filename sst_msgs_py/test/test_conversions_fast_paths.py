"""The plain-float readers and the KeyValue formatter used on the nodes' hot paths, against numpy and the
message fields themselves (an independent reading of the same message)."""

import math

import numpy as np
import pytest
from geometry_msgs.msg import Wrench, WrenchStamped
from hypothesis import given, settings
from hypothesis import strategies as st
from sensor_msgs.msg import JointState
from sst_msgs_py.conversions import (
    MessageError,
    format_value,
    joint_state_arrays,
    joint_state_floats,
    key_values,
    wrench_floats,
)

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)


def _wrench(f, t) -> WrenchStamped:
    w = WrenchStamped()
    w.wrench.force.x, w.wrench.force.y, w.wrench.force.z = f
    w.wrench.torque.x, w.wrench.torque.y, w.wrench.torque.z = t
    return w


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")
@settings(max_examples=200, deadline=None)
@given(st.tuples(finite, finite, finite), st.tuples(finite, finite, finite))
def test_wrench_floats_equal_the_fields_and_numpys_norms(f, t):
    force, torque, fn, tn = wrench_floats(_wrench(f, t))
    assert force == tuple(f) and torque == tuple(t)
    for got, v in ((fn, f), (tn, t)):
        want = float(np.linalg.norm(np.array(v)))
        # squares of components above ~1.3e154 overflow to inf (numpy's dot as well): rejected as too large
        assert got == pytest.approx(want, rel=1e-12) or (math.isinf(got) and want > 1e154)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("slot", range(6))
def test_wrench_floats_reject_every_non_finite_component(bad, slot):
    v = [1.0] * 6
    v[slot] = bad
    with pytest.raises(MessageError) as err:
        wrench_floats(_wrench(v[:3], v[3:]))
    assert err.value.reason == "nan"


def test_wrench_floats_take_a_bare_wrench():
    w = Wrench()
    w.force.z, w.torque.x = 3.0, -4.0
    assert wrench_floats(w) == ((0.0, 0.0, 3.0), (-4.0, 0.0, 0.0), 3.0, 4.0)


def _js(names, pos, vel=(), eff=()) -> JointState:
    m = JointState()
    m.name, m.position, m.velocity, m.effort = list(names), list(pos), list(vel), list(eff)
    return m


@settings(max_examples=100, deadline=None)
@given(st.permutations(["gamma_1", "gamma_2", "gamma_3", "extra"]),
       st.lists(finite, min_size=4, max_size=4), st.booleans())
def test_joint_state_floats_reorder_like_the_names_say(order, values, with_velocity):
    m = _js(order, values, values if with_velocity else ())
    pos, vel, eff = joint_state_floats(m, ("gamma_1", "gamma_2", "gamma_3"))
    by_name = dict(zip(order, values))
    assert pos == tuple(by_name[n] for n in ("gamma_1", "gamma_2", "gamma_3"))
    assert (vel == pos) if with_velocity else vel is None
    assert eff is None
    arrays = joint_state_arrays(m, ("gamma_1", "gamma_2", "gamma_3"))
    assert arrays[0].tolist() == list(pos)


@pytest.mark.parametrize(("msg", "reason"), [
    (_js(["gamma_1", "gamma_2"], [0.0, 0.0]), "wrong_names"),
    (_js(["gamma_1", "gamma_1", "gamma_2", "gamma_3"], [0.0] * 4), "wrong_names"),
    (_js(["gamma_1", "gamma_2", "gamma_3"], [0.0, 0.0]), "wrong_length"),
    (_js(["gamma_1", "gamma_2", "gamma_3"], [0.0] * 3, [0.0]), "wrong_length"),
    (_js(["gamma_1", "gamma_2", "gamma_3"], []), "missing_field"),
    (_js(["gamma_1", "gamma_2", "gamma_3"], [0.0, math.nan, 0.0]), "nan"),
    (_js(["gamma_3", "gamma_2", "gamma_1"], [math.inf, 0.0, 0.0]), "nan"),
    (_js(["gamma_1", "gamma_2", "gamma_3"], [0.0] * 3, [0.0, 0.0, -math.inf]), "nan"),
])
def test_joint_state_floats_rejections(msg, reason):
    with pytest.raises(MessageError) as err:
        joint_state_floats(msg, ("gamma_1", "gamma_2", "gamma_3"))
    assert err.value.reason == reason


def test_joint_state_floats_required_fields():
    m = _js(["gamma_1", "gamma_2", "gamma_3"], [0.1, 0.2, 0.3])
    for kw in ({"require_velocity": True}, {"require_effort": True}):
        with pytest.raises(MessageError) as err:
            joint_state_floats(m, ("gamma_1", "gamma_2", "gamma_3"), **kw)
        assert err.value.reason == "missing_field"


@settings(max_examples=200, deadline=None)
@given(st.one_of(st.floats(), st.booleans(), st.integers(), st.text(max_size=5),
                 st.lists(st.one_of(st.floats(), st.booleans(), st.integers()), max_size=5)))
def test_format_value_round_trips_floats_and_matches_key_values(value):
    text = format_value(value)
    assert key_values({"k": value})[0].value == text
    items = value if isinstance(value, list) else [value]
    parts = text.split(", ") if isinstance(value, list) and value else [text]
    if isinstance(value, list) and not value:
        assert text == ""
        return
    for item, part in zip(items, parts, strict=True):
        if isinstance(item, bool):
            assert part == str(item)
        elif isinstance(item, float):
            back = float(part)
            assert back == item or (math.isnan(back) and math.isnan(item))  # repr: full precision
        elif isinstance(item, int):
            assert int(part) == item
        else:
            assert part == item


def test_format_value_of_arrays_and_numpy_scalars():
    assert format_value(np.array([[0.1, 2.0], [3.0, 4.5]])) == "0.1, 2.0, 3.0, 4.5"
    assert format_value(np.float64(0.1)) == "0.1" and format_value(np.bool_(True)) == "True"
    assert format_value((1, 2.5, False)) == "1, 2.5, False"


def test_key_values_with_a_cache_match_and_reuse_one_keyvalue_per_key():
    cache: dict = {}
    texts = []
    lists = []
    for values in ({"gamma": (0.1, 0.2, 0.3), "kci": 0.5}, {"kci": 0.25, "reason": "low_kci"}):
        got = key_values(values, cache=cache)
        # read before the next call: the cached KeyValues are rewritten by it (the node publishes first)
        texts.append([(kv.key, kv.value) for kv in got])
        assert texts[-1] == [(kv.key, kv.value) for kv in key_values(values)]
        lists.append(got)
    assert lists[1][0] is lists[0][1] and set(cache) == {"gamma", "kci", "reason"}
