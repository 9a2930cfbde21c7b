"""Reading typed fields out of YAML documents, with errors that name the file and the field.

Shared by every file format the player reads (animations, robots, take journals), so that a bad value gets the
same kind of one-line message wherever it appears.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import yaml

from player.errors import InputError, UnknownNameError, excerpt


class FieldReader:
    """Reads values from one document and raises ``error_type`` naming ``source`` and the field path.

    Args:
        source: The file name used in messages.
        error_type: The :class:`InputError` subclass to raise.
    """

    def __init__(self, source: str, error_type: type[InputError] = InputError) -> None:
        self.source = source
        self.error_type = error_type

    def fail(self, field: str | None, problem: str) -> InputError:
        """Return (for the caller to raise) an error about ``field``."""
        return self.error_type(problem, source=self.source, field=field)

    def mapping(self, value: Any, field: str | None) -> Mapping[str, Any]:
        """Return ``value`` if it is a mapping with string keys."""
        if not isinstance(value, Mapping):
            raise self.fail(field, f"expected a mapping, found {_kind(value)}")
        for key in value:
            if not isinstance(key, str):
                raise self.fail(field, f"expected names as keys, found {key!r}")
        return value

    def sequence(self, value: Any, field: str | None) -> list[Any]:
        """Return ``value`` if it is a list."""
        if not isinstance(value, list):
            raise self.fail(field, f"expected a list, found {_kind(value)}")
        return value

    def required(self, mapping: Mapping[str, Any], key: str, field: str | None) -> Any:
        """Return ``mapping[key]``, or fail saying it is missing."""
        if key not in mapping:
            raise self.fail(_join(field, key), "missing (required)")
        return mapping[key]

    def number(
        self, value: Any, field: str | None, *, positive: bool = False, non_negative: bool = False
    ) -> float:
        """Return ``value`` as a finite float."""
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.fail(field, f"expected a number, found {_kind(value)}")
        try:
            number = float(value)
        except OverflowError:
            raise self.fail(field, f"expected a number below 1.8e308 in size, found {_kind(value)}") from None
        if not math.isfinite(number):
            raise self.fail(field, f"expected a finite number, found {value!r}")
        if positive and number <= 0:
            raise self.fail(field, f"expected a positive number, found {value!r}")
        if non_negative and number < 0:
            raise self.fail(field, f"expected a number >= 0, found {value!r}")
        return number

    def integer(
        self, value: Any, field: str | None, *, lower: int | None = None, upper: int | None = None
    ) -> int:
        """Return ``value`` as an int within ``[lower, upper]``."""
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(field, f"expected an integer, found {_kind(value)}")
        if (lower is not None and value < lower) or (upper is not None and value > upper):
            shown = value if value.bit_length() <= 64 else _kind(value)
            raise self.fail(field, f"expected an integer in [{lower}, {upper}], found {shown}")
        return int(value)

    def string(self, value: Any, field: str | None) -> str:
        """Return ``value`` if it is a string."""
        if not isinstance(value, str):
            raise self.fail(field, f"expected a string, found {_kind(value)}")
        return value

    def choice(self, value: Any, field: str | None, valid: Iterable[str], kind: str) -> str:
        """Return ``value`` if it is one of ``valid``; the error lists the valid names."""
        valid = tuple(valid)
        if not isinstance(value, str) or value not in valid:
            raise UnknownNameError(kind, value, valid, source=self.source, field=field)
        return value

    def unknown_keys(self, mapping: Mapping[str, Any], allowed: Iterable[str], field: str | None) -> None:
        """Fail on keys that are not in ``allowed`` (catches typos such as ``tangnets``)."""
        allowed = tuple(allowed)
        for key in mapping:
            if key not in allowed:
                raise UnknownNameError(
                    "field", key, allowed, source=self.source, field=field if field else None
                )


# libyaml's parser when PyYAML was built with it: the pure-Python one takes minutes on a file of 10^5 keys.
_SafeLoader: type[yaml.SafeLoader] = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class _Loader(_SafeLoader):  # type: ignore[misc, valid-type]
    """PyYAML's safe loader, reading numbers as YAML 1.2 does.

    PyYAML follows YAML 1.1, where ``1e-3`` and ``1e3`` (no decimal point) are strings; people type them as
    numbers, so they are read as floats here.
    """


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)


def load_yaml(
    path: str | os.PathLike[str], error_type: type[InputError] = InputError, *, max_bytes: int | None = None
) -> Any:
    """Load a YAML (or JSON) file safely: no object construction, syntax errors with line numbers.

    Args:
        path: The file.
        error_type: The :class:`InputError` subclass to raise.
        max_bytes: Refuse a file larger than this before parsing it (see :func:`read_text`).

    Raises:
        InputError: (of ``error_type``) when the file cannot be read or parsed, or repeats a key.
    """
    return parse_yaml(read_text(path, error_type, max_bytes=max_bytes), str(path), error_type)


def read_text(
    path: str | os.PathLike[str], error_type: type[InputError] = InputError, *, max_bytes: int | None = None
) -> str:
    """The UTF-8 text of a file.

    Args:
        path: The file.
        error_type: The :class:`InputError` subclass to raise.
        max_bytes: When given, a file larger than this is refused after reading at most one byte more (a
            special file such as ``/dev/zero`` included), before any parsing.

    Raises:
        InputError: (of ``error_type``) when the file cannot be read, or is larger than ``max_bytes``.
    """
    source = str(path)
    try:
        if max_bytes is not None:
            with open(path, "rb") as f:
                data = f.read(max_bytes + 1)
            if len(data) > max_bytes:
                raise error_type(
                    f"larger than {max_bytes:,} bytes; expected a smaller file (is it the right one?)",
                    source=source,
                )
            return data.decode("utf-8")
        return Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise error_type("file not found", source=source) from None
    except IsADirectoryError:
        raise error_type("is a directory, expected a file", source=source) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise error_type(f"cannot read: {exc}", source=source) from None


def parse_yaml(text: str, source: str, error_type: type[InputError] = InputError) -> Any:
    """Parse YAML text safely (no object construction), turning syntax errors into one-line errors."""
    return parse_yaml_node(text, source, error_type)[1]


def parse_yaml_node(
    text: str, source: str, error_type: type[InputError] = InputError
) -> tuple[yaml.Node | None, Any]:
    """Parse YAML text once into its node tree (with line numbers) and the data built from it.

    Raises:
        InputError: (of ``error_type``) on a syntax error, naming the line and column.
    """
    loader = _Loader(text)
    try:
        node = loader.get_single_node()
        if node is not None and "&" in text:  # no anchor, no alias: nothing can expand
            _check_expansion(node, source, error_type)
        if node is not None:
            _check_duplicate_keys(node, source, error_type)
        return node, (None if node is None else loader.construct_document(node))
    except ValueError as exc:  # int() of a number with more digits than Python converts (4300)
        raise error_type(
            f"a value YAML cannot turn into a number: {excerpt(str(exc))}", source=source
        ) from None
    except RecursionError:
        raise error_type("nested too deeply to read", source=source) from None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else None
        problem = " ".join(str(p) for p in (exc.context, exc.problem) if p) or "invalid YAML"
        raise error_type(f"YAML syntax error: {problem}", source=source, field=where) from None
    except yaml.YAMLError as exc:
        raise error_type(f"YAML error: {exc}".replace("\n", " "), source=source) from None
    finally:
        loader.dispose()


#: The most values a document may hold once its aliases (``*name``) are expanded, and the most expansion may add
#: over the values written: a few kilobytes of anchors and aliases can stand for billions of values ("billion
#: laughs"), and every reader after the parser walks the expanded document.
MAX_EXPANDED_VALUES = 2_000_000
MAX_ALIAS_GROWTH = 10


def _check_expansion(root: yaml.Node, source: str, error_type: type[InputError]) -> None:
    """Refuse a document whose aliases expand it far beyond what was written, or that refers to itself."""
    sizes: dict[int, int] = {}
    written = 0
    stack: list[tuple[yaml.Node, bool]] = [(root, False)]
    open_nodes: set[int] = set()
    while stack:
        node, children_done = stack.pop()
        key = id(node)
        if children_done:
            open_nodes.discard(key)
            size = 1 + sum(sizes[id(child)] for child in _children(node))
            sizes[key] = size
            if size > MAX_EXPANDED_VALUES:
                break
            continue
        if key in sizes:
            continue
        if key in open_nodes:
            raise error_type(
                "an alias refers to a value that contains it (a recursive document)", source=source
            )
        written += 1
        open_nodes.add(key)
        stack.append((node, True))
        stack.extend((child, False) for child in _children(node) if id(child) not in sizes)
    expanded = sizes.get(id(root), MAX_EXPANDED_VALUES + 1)
    if expanded > MAX_EXPANDED_VALUES or expanded > MAX_ALIAS_GROWTH * written + 10_000:
        shown = f"more than {MAX_EXPANDED_VALUES:,}" if expanded > MAX_EXPANDED_VALUES else f"{expanded:,}"
        raise error_type(
            f"its aliases expand {written:,} written values to {shown}; expected at most "
            f"{MAX_ALIAS_GROWTH}x what is written (write the values out, or use fewer aliases)",
            source=source,
        )


def _check_duplicate_keys(root: yaml.Node, source: str, error_type: type[InputError]) -> None:
    """Refuse a mapping that repeats a key: YAML keeps the last one silently (a whole track or channel vanishes).

    Every file format reads through here, so one rule holds for animations, robots and rigs alike. A node
    reached twice through aliases is checked once.
    """
    seen_nodes: set[int] = set()
    stack: list[tuple[yaml.Node, str | None]] = [(root, None)]
    while stack:
        node, path = stack.pop()
        if id(node) in seen_nodes:
            continue
        seen_nodes.add(id(node))
        if isinstance(node, yaml.MappingNode):
            first: dict[str, int] = {}
            for key_node, value_node in node.value:
                name = str(key_node.value)
                line = key_node.start_mark.line + 1
                if name in first and name != "<<":  # "<<" is YAML's merge key, repeatable
                    raise error_type(
                        f"duplicate name {excerpt(repr(name))} (line {line}; first given at line {first[name]})",
                        source=source,
                        field=_join(path, name),
                    )
                first[name] = line
                stack.append((value_node, _join(path, name)))
        elif isinstance(node, yaml.SequenceNode):
            stack.extend((item, f"{path or ''}[{i}]") for i, item in enumerate(node.value))


def _children(node: yaml.Node) -> list[yaml.Node]:
    if isinstance(node, yaml.MappingNode):
        return [part for pair in node.value for part in pair]
    if isinstance(node, yaml.SequenceNode):
        return list(node.value)
    return []


def _join(field: str | None, key: str) -> str:
    return f"{field}.{key}" if field else key


def _kind(value: Any) -> str:
    if value is None:
        return "nothing (null)"
    if isinstance(value, bool):
        return f"a boolean ({value})"
    if isinstance(value, str):
        return f"a string ({excerpt(repr(value))})"
    if isinstance(value, int) and value.bit_length() > 64:
        return f"an integer of about {int(value.bit_length() * 0.30103) + 1:,} digits"
    if isinstance(value, int | float):
        return f"a number ({value!r})"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, Mapping):
        return "a mapping"
    return type(value).__name__
