"""Safe YAML reading with file:line:column errors, shared by every config file we load.

`load_yaml(path)` reads a file defensively (size limit, binary and empty files, YAML 1.1 traps:
`1e-3` is a float here, `on`/`no` stay strings, duplicate keys are errors, no tags beyond the
safe schema). `validate(model, data, root, path)` runs a pydantic model and turns every error
into `file:line:column: field.path: message`, located through the composed YAML node tree
(notes/ecosystem.md §5; the same idea as dagster PR #26962).
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any, TypeVar

import yaml
from pydantic import BaseModel, ValidationError

MAX_CONFIG_BYTES = 1_000_000
"""Largest config file we read: scenarios are a few hundred bytes."""

ModelT = TypeVar("ModelT", bound=BaseModel)


class ConfigError(Exception):
    """A config file is unusable; the message names the file (and line) and is shown as is."""


_FLOAT_12 = re.compile(
    r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
    |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
    |\.[0-9_]+(?:[eE][-+][0-9]+)?
    |[-+]?\.(?:inf|Inf|INF)
    |\.(?:nan|NaN|NAN))$""",
    re.X,
)


class _StrictLoader(yaml.SafeLoader):
    """SafeLoader with YAML 1.2 floats and booleans and duplicate-key errors."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: dict[Any, yaml.Node] = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if key in seen:
                first = seen[key].start_mark
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {key!r} (first defined on line {first.line + 1})", key_node.start_mark
                )
            seen[key] = key_node
        return super().construct_mapping(node, deep=deep)


_YAML11_ONLY = ("tag:yaml.org,2002:bool", "tag:yaml.org,2002:float", "tag:yaml.org,2002:timestamp")
# Rebuild the implicit resolvers: drop YAML 1.1 bool (yes/no/on/off) and float rules, add 1.2 ones.
_StrictLoader.yaml_implicit_resolvers = {
    first: [(tag, regexp) for tag, regexp in resolvers if tag not in _YAML11_ONLY]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
# Only plain data: no !!binary, !!timestamp, !!set, !!omap, !!pairs (and never python/* tags).
_PLAIN = ("null", "bool", "int", "float", "str", "seq", "map")
_StrictLoader.yaml_constructors = {
    tag: constructor
    for tag, constructor in yaml.SafeLoader.yaml_constructors.items()
    if tag is None or tag.removeprefix("tag:yaml.org,2002:") in _PLAIN
}
_StrictLoader.add_implicit_resolver("tag:yaml.org,2002:bool", re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"), list("tTfF"))
_StrictLoader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_12, list("-+0123456789."))


def _read_text(path: Path) -> str:
    try:
        size = path.stat().st_size
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such file") from None
    except OSError as error:
        raise ConfigError(f"{path}: cannot read: {error.strerror}") from None
    if path.is_dir():
        raise ConfigError(f"{path}: is a folder, expected a YAML file")
    if size > MAX_CONFIG_BYTES:
        raise ConfigError(f"{path}: file is {size} bytes, larger than the {MAX_CONFIG_BYTES}-byte limit for config files")
    raw = path.read_bytes()
    if b"\x00" in raw:
        raise ConfigError(f"{path}: binary file (contains NUL bytes), expected YAML text")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as error:
        raise ConfigError(f"{path}: not UTF-8 text (byte {error.start})") from None
    if not text.strip():
        raise ConfigError(f"{path}: file is empty")
    return text


def load_yaml(path: str | Path) -> tuple[Any, yaml.Node]:
    """Read `path` as strict YAML; return (data, composed root node) or raise ConfigError."""
    path = Path(path)
    text = _read_text(path)
    try:
        root = yaml.compose(text, Loader=_StrictLoader)
        data = yaml.load(text, Loader=_StrictLoader)  # noqa: S506 - _StrictLoader is a SafeLoader
    except yaml.MarkedYAMLError as error:
        mark = error.problem_mark or error.context_mark
        where = f"{path}:{mark.line + 1}:{mark.column + 1}" if mark else str(path)
        problem = error.problem or "invalid YAML"
        if "could not determine a constructor" in problem:
            tag = problem.rsplit(" ", 1)[-1]
            problem = f"YAML tag {tag} is not allowed; only plain data (mappings, lists, numbers, strings)"
        raise ConfigError(f"{where}: {problem}") from None
    except yaml.YAMLError as error:
        raise ConfigError(f"{path}: invalid YAML: {error}") from None
    if data is None:
        raise ConfigError(f"{path}: file is empty (no YAML content)")
    if not isinstance(data, dict):
        raise ConfigError(f"{path}:1:1: expected a mapping of keys at the top level, got {type(data).__name__}")
    return data, root


def node_at(root: yaml.Node, loc: tuple[Any, ...], *, key: bool = False) -> yaml.Node:
    """The deepest YAML node along a pydantic error location (the key node if `key`)."""
    node = root
    for depth, part in enumerate(loc):
        if isinstance(node, yaml.MappingNode):
            pair = next(((k, v) for k, v in node.value if k.value == str(part)), None)
            if pair is None:
                continue  # e.g. a discriminator tag pydantic inserts into loc
            node = pair[0] if key and depth == len(loc) - 1 else pair[1]
        elif isinstance(node, yaml.SequenceNode) and isinstance(part, int) and part < len(node.value):
            node = node.value[part]
        else:
            break
    return node


def format_errors(error: ValidationError, root: yaml.Node, path: Path | str) -> str:
    lines = []
    for item in error.errors():
        loc = tuple(item["loc"])
        mark = node_at(root, loc, key=item["type"] == "extra_forbidden").start_mark
        field = ".".join(str(part) for part in loc) or "(top level)"
        message = item["msg"].removeprefix("Value error, ")
        if item["type"] == "extra_forbidden":
            message = "unknown key"
        lines.append(f"{path}:{mark.line + 1}:{mark.column + 1}: {field}: {message}")
    return "\n".join(lines)


def validate(model: type[ModelT], data: Any, root: yaml.Node, path: Path | str) -> ModelT:
    """Validate `data` with `model`; errors become one ConfigError listing file:line:col lines."""
    try:
        return model.model_validate(data)
    except ValidationError as error:
        raise ConfigError(format_errors(error, root, path)) from None


def load_model(model: type[ModelT], path: str | Path) -> ModelT:
    """load_yaml + validate in one call."""
    data, root = load_yaml(path)
    return validate(model, data, root, path)
