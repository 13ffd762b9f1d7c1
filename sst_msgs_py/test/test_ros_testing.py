"""The test harness picks the contract's QoS for plain and namespaced topic names."""

from sst_msgs_py.testing.ros import contract_profile

from sst_msgs_py import qos, topics


def test_contract_profile_of_plain_and_namespaced_names():
    for name in ("wrench", "/wrench", "/load/wrench", "/a/b/wrench"):
        assert contract_profile(name) == qos.profile(topics.WRENCH)
    assert contract_profile("/ns/joint_states") == qos.profile(topics.JOINT_STATES)
    assert contract_profile("/ns/forward_position_controller/commands") == qos.profile(topics.FORWARD_COMMANDS)
    assert contract_profile("/ns/not_a_contract_topic") == qos.RELIABLE
    assert contract_profile("/ns/xwrench") == qos.RELIABLE  # a whole name component, not a suffix
