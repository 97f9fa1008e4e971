"""A node of a run nothing outside can reach (``gimbal_common.ros.private_run``, set by the runner)
starts without parameter services and publishes no /parameter_events; without the mark (``up``, a
node started by hand, an opened run) it has both. Its parameters are declared and read the same."""

from __future__ import annotations

import pytest
from gimbal_common.ros import private_run
from gimbal_plant.base_motion_node import BaseMotionNode
from rcl_interfaces.msg import ParameterEvent
from rclpy.publisher import Publisher

pytestmark = pytest.mark.ros


def _built(context, monkeypatch, private: bool):
    """The node's parameter services, its parameters, its publishers' topics and what it published
    on /parameter_events, built with or without the mark."""
    if private:
        monkeypatch.setenv(private_run.PRIVATE_RUN_ENV, "1")
    else:
        monkeypatch.delenv(private_run.PRIVATE_RUN_ENV, raising=False)
    events: list = []

    def publish(pub, msg) -> None:
        if isinstance(msg, ParameterEvent):
            events.append(pub.topic_name)
        REAL_PUBLISH(pub, msg)

    monkeypatch.setattr(Publisher, "publish", publish)
    node = BaseMotionNode(context=context)
    services = {name for name, _types in node.get_service_names_and_types_by_node(node.get_name(), "/")}
    parameters = {name: p.value for name, p in node._parameters.items()}
    publishers = {pub.topic_name for pub in node.publishers}
    node.destroy_node()
    return {s for s in services if "parameter" in s}, parameters, publishers, events


REAL_PUBLISH = Publisher.publish


def test_a_private_runs_node_has_no_parameter_services_and_no_events_and_the_same_parameters(
    context, monkeypatch
):
    services, parameters, publishers, events = _built(context, monkeypatch, private=True)
    open_services, open_parameters, open_publishers, open_events = _built(context, monkeypatch, private=False)
    assert len(open_services) == 6 and services == set()
    assert "/parameter_events" in open_publishers and "/parameter_events" not in publishers
    assert len(open_events) > 10 and set(open_events) == {"/parameter_events"}
    assert len(events) <= 2  # rclpy's own two (use_sim_time, its type description) in Node.__init__
    assert parameters == open_parameters


def test_the_runner_marks_a_private_run_and_not_an_opened_one():
    env: dict[str, str] = {}
    assert not private_run.is_private(env)
    private_run.mark_private(env)
    assert private_run.is_private(env)
