"""Strict reading of YAML user files (vehicles, scenarios): typed fields with their paths.

Every user mistake raises InputError naming the file, the dotted field path, the offending
value and what was expected, so command lines can print one line and exit non-zero.
"""

from __future__ import annotations

import difflib
import math
import re
from pathlib import Path
from typing import Any, NoReturn

import yaml

Vec3 = tuple[float, float, float]

# Names become C identifier prefixes/suffixes in generated code, so keep them plain ASCII,
# short, and not a C keyword.
IDENTIFIER = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,31}")
C_KEYWORDS = frozenset(
    "auto break case char const continue default do double else enum extern float for goto if "
    "inline int long register restrict return short signed sizeof static struct switch typedef "
    "union unsigned void volatile while bool true false".split()
)
IDENTIFIER_TEXT = "an identifier matching ^[A-Za-z][A-Za-z0-9_]{0,31}$ (not a C keyword)"

class InputError(Exception):
    """A problem in a user file: where it is, what was found, what was expected."""

    def __init__(self, file: str, field: str, value: str, expected: str) -> None:
        super().__init__(file, field, value, expected)  # keeps the error picklable
        self.file = file
        self.field = field
        self.value = value
        self.expected = expected

    def __str__(self) -> str:
        text = f"{self.file}: {self.field}: got {self.value}: expected {self.expected}"
        return " ".join(text.splitlines())


def show(value: Any) -> str:
    """Short repr of an offending value, so messages stay one readable line."""
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


# --------------------------------------------------------------------------------------------
# YAML loading


class StrictLoader(yaml.SafeLoader):
    """SafeLoader that rejects duplicate keys (PyYAML silently keeps the last one)."""

    def construct_mapping(self, node: yaml.Node, deep: bool = False) -> dict[Any, Any]:
        if isinstance(node, yaml.MappingNode):
            seen: set[Any] = set()
            for key_node, _ in node.value:
                # Merge keys (<<) may legitimately be overridden; only explicit keys count.
                if not isinstance(key_node, yaml.ScalarNode) or key_node.tag.endswith(":merge"):
                    continue
                key = self.construct_object(key_node)
                if key in seen:
                    raise yaml.constructor.ConstructorError(
                        "while constructing a mapping", node.start_mark,
                        f"found duplicate key {key!r}", key_node.start_mark,
                    )
                seen.add(key)
        return super().construct_mapping(node, deep=deep)


# YAML 1.1 reads 1e3 and 2.5e3 (no dot, or unsigned exponent) as text; engineers write them
# as numbers, so resolve them as floats here.
StrictLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
    list("-+.0123456789"),
)


def read_document(path: Path, file: str) -> Any:
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(file, "(file)", show(file), "an existing file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(file, "(file)", show(file), f"a readable UTF-8 file ({exc})") from None
    try:
        return yaml.load(text, Loader=StrictLoader)  # a SafeLoader: no arbitrary objects
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else "(yaml)"
        problem = exc.problem or exc.context or "syntax error"
        raise InputError(file, where, show(problem), "valid YAML") from None
    except yaml.YAMLError as exc:
        raise InputError(file, "(yaml)", show(str(exc)), "valid YAML") from None
    except (ValueError, OverflowError) as exc:  # e.g. an impossible date such as 2020-13-45
        raise InputError(file, "(yaml)", show(str(exc)), "valid YAML values") from None


# --------------------------------------------------------------------------------------------
# Typed reading of one mapping of the document, with its dotted path for messages


def join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


def number(file: str, field: str, value: Any, *, positive: bool = False,
            nonnegative: bool = False) -> float:
    """A finite float from an int/float (bool is not a number here), with an optional sign."""
    if isinstance(value, bool):
        raise InputError(file, field, show(value), "a number (true/false is not a number)")
    if not isinstance(value, (int, float)):
        raise InputError(file, field, show(value), "a number")
    try:
        x = float(value)
    except OverflowError:  # a huge YAML integer
        raise InputError(file, field, show(value), "a finite number") from None
    if not math.isfinite(x):
        raise InputError(file, field, show(value), "a finite number")
    if positive and not x > 0.0:
        raise InputError(file, field, show(value), "a number > 0")
    if nonnegative and not x >= 0.0:
        raise InputError(file, field, show(value), "a number >= 0")
    return x


def numbers(file: str, field: str, value: Any, n: int, *, nonnegative: bool = False
             ) -> tuple[float, ...]:
    """A list of exactly n finite numbers, as floats."""
    if not isinstance(value, list) or len(value) != n:
        raise InputError(file, field, show(value), f"a list of {n} numbers")
    return tuple(
        number(file, f"{field}[{i}]", v, nonnegative=nonnegative) for i, v in enumerate(value)
    )


class Map:
    """One mapping of the document at `path`; its keys are checked when it is opened."""

    def __init__(self, file: str, path: str, data: Any, allowed: tuple[str, ...],
                 required: tuple[str, ...] = ()) -> None:
        self.file = file
        self.path = path
        where = path or "(document)"
        if not isinstance(data, dict):
            raise InputError(file, where, show(data),
                               f"a mapping with keys {', '.join(allowed)}")
        for key in data:
            if not isinstance(key, str):
                raise InputError(file, where, show(key), "text keys only")
            if key not in allowed:
                hint = difflib.get_close_matches(key.lower(), allowed, n=1, cutoff=0.6)
                did_you_mean = f" (did you mean {hint[0]!r}?)" if hint else ""
                raise InputError(file, self.field(key), show(key),
                                   f"one of the keys {', '.join(allowed)}{did_you_mean}")
        for key in required:
            if data.get(key) is None:
                got = "None" if key in data else "(missing)"
                raise InputError(file, self.field(key), got, "a value (required key)")
        self.data: dict[str, Any] = data

    def field(self, key: str) -> str:
        return join(self.path, key)

    def fail(self, key: str, value: Any, expected: str) -> NoReturn:
        raise InputError(self.file, self.field(key), show(value), expected)

    def get(self, key: str) -> Any:
        """The raw value, or None when absent or written as an empty value (`key:`)."""
        return self.data.get(key)

    def number(self, key: str, default: float | None = None, *, positive: bool = False,
               nonnegative: bool = False) -> float:
        value = self.get(key)
        if value is None and default is not None:
            return default
        return number(self.file, self.field(key), value, positive=positive,
                       nonnegative=nonnegative)

    def numbers(self, key: str, n: int, default: tuple[float, ...] | None = None, *,
                nonnegative: bool = False) -> tuple[float, ...]:
        value = self.get(key)
        if value is None and default is not None:
            return default
        return numbers(self.file, self.field(key), value, n, nonnegative=nonnegative)

    def vec3(self, key: str, default: Vec3 | None = None) -> Vec3:
        x, y, z = self.numbers(key, 3, default)
        return (x, y, z)

    def string(self, key: str, default: str | None = None) -> str:
        value = self.get(key)
        if value is None and default is not None:
            return default
        if not isinstance(value, str):
            self.fail(key, value, "a text string")
        return value

    def identifier(self, key: str, default: str | None = None) -> str:
        value = self.get(key)
        if value is None and default is not None:
            value = default
        if not is_identifier(value):
            self.fail(key, value, IDENTIFIER_TEXT)
        return value

    def integer(self, key: str, lo: int, hi: int, default: int | None = None) -> int:
        value = self.get(key)
        if value is None and default is not None:
            return default
        if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
            self.fail(key, value, f"an integer {lo}..{hi}")
        return value

    def choice(self, key: str, options: tuple[str, ...], default: str | None = None) -> str:
        value = self.get(key)
        if value is None and default is not None:
            return default
        if value not in options:
            self.fail(key, value, "one of " + ", ".join(repr(o) for o in options))
        return value

    def mapping(self, key: str, allowed: tuple[str, ...], required: tuple[str, ...] = ()
                ) -> Map | None:
        value = self.get(key)
        return None if value is None else Map(self.file, self.field(key), value, allowed,
                                               required)

    def items(self, key: str) -> list[tuple[str, Any]]:
        """(path, raw item) for a list; an absent list is empty."""
        value = self.get(key)
        if value is None:
            return []
        if not isinstance(value, list):
            self.fail(key, value, "a list")
        return [(f"{self.field(key)}[{i}]", item) for i, item in enumerate(value)]


def is_identifier(value: Any) -> bool:
    return (isinstance(value, str) and IDENTIFIER.fullmatch(value) is not None
            and value not in C_KEYWORDS)


