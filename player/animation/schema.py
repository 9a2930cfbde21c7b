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

from player.errors import InputError, UnknownNameError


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
        number = float(value)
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
            raise self.fail(field, f"expected an integer in [{lower}, {upper}], found {value}")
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


def load_yaml(path: str | os.PathLike[str], error_type: type[InputError] = InputError) -> Any:
    """Load a YAML (or JSON) file safely: no object construction, syntax errors with line numbers.

    Raises:
        InputError: (of ``error_type``) when the file cannot be read or parsed.
    """
    return parse_yaml(read_text(path, error_type), str(path), error_type)


def read_text(path: str | os.PathLike[str], error_type: type[InputError] = InputError) -> str:
    """The UTF-8 text of a file.

    Raises:
        InputError: (of ``error_type``) when the file cannot be read.
    """
    source = str(path)
    try:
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
        return node, (None if node is None else loader.construct_document(node))
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else None
        problem = " ".join(str(p) for p in (exc.context, exc.problem) if p) or "invalid YAML"
        raise error_type(f"YAML syntax error: {problem}", source=source, field=where) from None
    except yaml.YAMLError as exc:
        raise error_type(f"YAML error: {exc}".replace("\n", " "), source=source) from None
    finally:
        loader.dispose()


def _join(field: str | None, key: str) -> str:
    return f"{field}.{key}" if field else key


def _kind(value: Any) -> str:
    if value is None:
        return "nothing (null)"
    if isinstance(value, bool):
        return f"a boolean ({value})"
    if isinstance(value, str):
        return f"a string ({value!r})"
    if isinstance(value, int | float):
        return f"a number ({value!r})"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, Mapping):
        return "a mapping"
    return type(value).__name__
