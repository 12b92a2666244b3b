"""Parameter documentation: docs/parameters.md is generated, every parameter has a description,
a unit and a range its values satisfy, and nodes declare them with ROS descriptors."""
from __future__ import annotations

import importlib
import subprocess
import sys

import pytest
import yaml

from thor_wbc.params import REPO_ROOT, NodeParams, ParamDoc, ParamDocError
from thor_wbc.ros.interfaces import NODES


def _node_params(name: str) -> NodeParams:
    return importlib.import_module(NODES[name].module).PARAMS


def test_parameter_doc_is_generated_from_the_code():
    res = subprocess.run([sys.executable, str(REPO_ROOT / "scripts" / "gen_parameter_doc.py"), "--check"],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr


@pytest.mark.parametrize("name", sorted(NODES))
def test_every_parameter_is_documented_and_its_value_admitted(name):
    p = _node_params(name)
    assert p.section == name
    values = p.defaults()
    p.check(values)                                   # a description and a unit for each
    assert p.unused() == [], "doc entries that document no parameter"
    outside = {n: v for n, v in values.items() if not p.lookup(n).admits(v)}
    assert not outside, f"values outside their documented range or choices: {outside}"


def test_the_runners_overrides_are_inside_the_declared_ranges():
    """Real time and other control rates (run_stack.py --realtime --rate-hz R --time-scale S) stay declarable."""
    from thor_wbc.ros.runner import REALTIME_OVERRIDES, timing_overrides

    sets = [REALTIME_OVERRIDES] + [timing_overrides(list(NODES), realtime=True, rate_hz=r, time_scale=0.25)
                                   for r in (222.22222222222223, 250.0, 400.0, 500.0, 1000.0)]
    for overrides in sets:
        for node, params in overrides.items():
            p = _node_params(node)
            for key, text in params.items():
                d = p.lookup(key) or (p.options[key][1] if key in p.options else None)
                assert d is not None, f"{node}: the runner sets {key}, which has no doc"
                assert d.admits(yaml.safe_load(text)), f"{node}: {key}:={text} is outside {d.range_text()}"


def test_a_doc_needs_a_description_and_a_unit_and_ranges_read_as_written():
    for text, unit in (("", "m"), ("a length", ""), (" ", " ")):
        with pytest.raises(ParamDocError):
            ParamDoc(text, unit)
    assert ParamDoc("x", "-", gt=0, le=1).range_text() == "(0, 1]"
    assert ParamDoc("x", "-", ge=0).range_text() == "≥ 0"
    assert ParamDoc("x", "-", ge=0, le=1).admits([0.0, 1.0]) and not ParamDoc("x", "-", gt=0).admits(0.0)
    assert ParamDoc("x", 'enum: a|""').choices == ("a", "")


@pytest.fixture
def ros_context():
    import rclpy
    context = rclpy.Context()
    rclpy.init(context=context)
    yield context
    rclpy.try_shutdown(context=context)


def _docs_test_params(tmp_path, docs) -> NodeParams:
    f = tmp_path / "docs_test.yaml"
    f.write_text("docs_test:\n  ros__parameters:\n    gain: 2.0\n    count: 3\n    kind: a\n"
                 "    nested: {x: [1.0, 2.0], y: [0.5]}\n")
    return NodeParams("docs_test", (str(f),), docs)


DOCS = {"gain": ParamDoc("a gain", "1/s", ge=0, le=5), "count": ParamDoc("a count", "-", ge=1),
        "kind": ParamDoc("a kind", "enum: a|b"), "nested.*": ParamDoc("lengths", "m", ge=0)}


def test_declared_parameters_carry_description_unit_and_range(tmp_path, ros_context):
    import rclpy
    from thor_wbc.ros.params import declare_node_params

    node = rclpy.create_node("docs_test", context=ros_context, start_parameter_services=False)
    try:
        values = declare_node_params(node, _docs_test_params(tmp_path, DOCS))
        assert values == {"gain": 2.0, "count": 3, "kind": "a", "nested": {"x": [1.0, 2.0], "y": [0.5]}}
        gain, count, kind, x = node.describe_parameters(["gain", "count", "kind", "nested.x"])
        assert gain.description == "a gain [1/s]"
        assert (gain.floating_point_range[0].from_value, gain.floating_point_range[0].to_value) == (0.0, 5.0)
        assert gain.floating_point_range[0].step == 0.0
        assert count.integer_range[0].from_value == 1 and count.integer_range[0].to_value == 2 ** 63 - 1
        assert kind.additional_constraints == "one of: a, b"
        assert x.description == "lengths [m]" and x.additional_constraints == "each element ≥ 0"
    finally:
        node.destroy_node()


def test_an_undocumented_parameter_stops_the_declaration(tmp_path, ros_context):
    import rclpy
    from thor_wbc.ros.params import declare_node_params

    node = rclpy.create_node("docs_test", context=ros_context, start_parameter_services=False)
    try:
        with pytest.raises(ParamDocError, match=r"without a description and unit: \['count'\]"):
            declare_node_params(node, _docs_test_params(tmp_path, {k: v for k, v in DOCS.items() if k != "count"}))
        assert not node.has_parameter("gain"), "nothing is declared before every parameter is documented"
    finally:
        node.destroy_node()


def test_a_value_outside_its_range_is_refused(tmp_path, ros_context):
    import rclpy
    from rclpy.exceptions import InvalidParameterValueException
    from rclpy.parameter import Parameter
    from thor_wbc.ros.params import declare_node_params

    node = rclpy.create_node("docs_test", context=ros_context, start_parameter_services=False,
                             parameter_overrides=[Parameter("gain", value=7.0)])
    try:
        with pytest.raises(InvalidParameterValueException):
            declare_node_params(node, _docs_test_params(tmp_path, DOCS))
    finally:
        node.destroy_node()


ROS_OWN = {"use_sim_time", "start_type_description_service"}
"""Parameters rclpy declares on every node."""


@pytest.mark.parametrize("name", sorted(NODES))
def test_a_node_declares_exactly_its_documented_parameters(name):
    """Built in this process: every parameter the node declares is in its params files or its options, with
    the documented description; every documented option is declared (nothing undocumented on the graph)."""
    import rclpy

    p = _node_params(name)
    module = importlib.import_module(NODES[name].module)
    node_class = next(v for k, v in vars(module).items() if k.endswith("Node") and isinstance(v, type)
                      and v.__module__ == module.__name__)
    rclpy.init()
    try:
        node = node_class()
    except Exception:
        rclpy.try_shutdown()
        raise
    try:
        declared = set(node._parameters) - ROS_OWN
        files = {n for n, v in p.defaults().items() if not (isinstance(v, list) and not v)}
        assert declared == files | set(p.options), (sorted(declared - files - set(p.options)),
                                                      sorted((files | set(p.options)) - declared))
        for option, (_, d) in p.options.items():
            assert node.describe_parameter(option).description == d.description()
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
