import pytest
import yaml

from player.animation import schema
from player.animation.schema import FieldReader, parse_yaml, parse_yaml_node
from player.errors import InputError, RobotConfigError


def test_numbers_in_exponent_form_are_floats_as_in_yaml_1_2():
    doc = parse_yaml("a: [1e-3, 1e3, -2E+2, 1.5e-3, 10, .5, 0x10]\nb: [1e, e1, '1e-3']", "f.yaml")
    assert doc["a"] == [0.001, 1000.0, -200.0, 0.0015, 10, 0.5, 16]
    assert all(isinstance(x, float) for x in doc["a"][:4])
    assert doc["b"] == ["1e", "e1", "1e-3"]  # not numbers, or quoted: strings stay strings


def test_yaml_is_loaded_safely_and_syntax_errors_give_the_line():
    with pytest.raises(InputError, match=r"f.yaml: line 1, column \d+: YAML syntax error"):
        parse_yaml("a: !!python/object/apply:os.system ['true']", "f.yaml")
    with pytest.raises(RobotConfigError, match=r"r.yaml: line 2, column \d+: YAML syntax error"):
        parse_yaml("a: [1, 2\nb: 3", "r.yaml", RobotConfigError)


def test_field_reader_names_source_field_and_expectation():
    r = FieldReader("x.yaml")
    with pytest.raises(InputError, match=r"^x.yaml: a.b: expected a positive number, found -1$"):
        r.number(-1, "a.b", positive=True)
    with pytest.raises(InputError, match=r"unknown mode 'z'; expected one of: p, q"):
        r.choice("z", "m", ("p", "q"), "mode")
    with pytest.raises(InputError, match=r"expected a number, found a boolean"):
        r.number(True, "n")


@pytest.mark.skipif(not yaml.__with_libyaml__, reason="PyYAML built without libyaml")
def test_files_are_parsed_by_libyaml_when_available():
    # The pure-Python parser took about two minutes on an animation of 200,000 keys (libyaml: seconds).
    assert issubclass(schema._Loader, yaml.CSafeLoader)


def test_parse_yaml_node_gives_the_data_and_the_node_tree_of_one_parse():
    node, data = parse_yaml_node("a: [1e-3, 2]\nb: {c: x}\n", "f.yaml")
    assert data == {"a": [0.001, 2], "b": {"c": "x"}}
    assert isinstance(node, yaml.MappingNode)
    assert [(k.value, k.start_mark.line) for k, _ in node.value] == [("a", 0), ("b", 1)]
    assert parse_yaml_node("# nothing\n", "f.yaml") == (None, None)
