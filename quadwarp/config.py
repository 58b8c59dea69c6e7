"""Configs as nested dataclasses: YAML files, dotted CLI overrides, help text from field docstrings.

A schema is a ``@dataclass`` whose fields each carry an attribute docstring::

    @dataclass
    class PPOConfig:
        gamma: float = 0.99
        \"\"\"Discount factor per policy step.\"\"\"

``load_config(PPOConfig, "configs/ppo.yaml", ["gamma=0.98", "model.actor_hidden_dims=[256, 128]"])``
starts from the defaults, applies the file, then the overrides (values parsed as YAML),
checking every key and type; ``save_config`` writes the resolved config that a run used.
"""

from __future__ import annotations

import ast
import copy
import dataclasses
import inspect
import os
import textwrap
import types
import typing
from pathlib import Path
from typing import Any, TypeVar

import yaml

from .fileio import atomic_write

T = TypeVar("T")


class ConfigError(ValueError):
    """A config file or override that does not fit the schema; the message names the dotted key."""


def load_config(cls: type[T], path: str | os.PathLike | None = None, overrides: list[str] | tuple[str, ...] = ()) -> T:
    """An instance of the dataclass ``cls``: defaults, then the YAML file at ``path``, then ``key.sub=value`` overrides."""
    data: dict[str, Any] = {}
    if path is not None:
        text = Path(path).read_text()
        try:
            loaded = yaml.safe_load(text)
        except yaml.YAMLError as err:
            raise ConfigError(f"{path}: not valid YAML: {err}") from None
        if loaded is not None and not isinstance(loaded, dict):
            raise ConfigError(f"{path}: expected a mapping at the top level, got {type(loaded).__name__}")
        data = loaded or {}
    cfg = from_dict(cls, data)
    for item in overrides:
        cfg = apply_override(cfg, item)
    return cfg


def from_dict(cls: type[T], data: dict[str, Any], prefix: str = "") -> T:
    """An instance of ``cls`` from a (partial) nested mapping; missing keys keep their defaults."""
    return _merge(cls(), data, prefix)


def apply_override(cfg: T, item: str) -> T:
    """A copy of ``cfg`` with one ``a.b.c=value`` override applied (the value is parsed as YAML). A key into a
    dict-typed field sets one entry and keeps the others (``env.rewards.collision.params.threshold=2``)."""
    key, sep, text = item.partition("=")
    key = key.strip()
    parts = key.split(".")
    if not sep or not key or any(not part for part in parts):
        raise ConfigError(f"override {item!r}: expected KEY=VALUE with a dotted KEY such as ppo.gamma=0.99")
    try:
        value = yaml.safe_load(text) if text.strip() else ""
    except yaml.YAMLError as err:
        raise ConfigError(f"override {item!r}: value is not valid YAML: {err}") from None
    parts, value = _into_dict_field(cfg, parts, value, item)
    nested: Any = value
    for part in reversed(parts):
        nested = {part: nested}
    return _merge(cfg, nested, "")


def _into_dict_field(cfg: Any, parts: list[str], value: Any, item: str) -> tuple[list[str], Any]:
    """A key that runs past a dict-typed field into its entries (``env.terrain.tile_params.enclosure.top_max_m``)
    sets that one entry, the dict's others kept: returns the key up to the field and the field's new dict. Any other
    key comes back as it was (``_merge`` checks it)."""
    obj = cfg
    for i, part in enumerate(parts):
        if not (dataclasses.is_dataclass(obj) and part in {f.name for f in dataclasses.fields(obj)}):
            break
        obj = getattr(obj, part)
        if isinstance(obj, dict) and i + 1 < len(parts):
            new = copy.deepcopy(obj)
            entry = new
            for j, sub in enumerate(parts[i + 1:-1], start=i + 1):
                entry = entry.setdefault(sub, {})
                if not isinstance(entry, dict):
                    raise ConfigError(f"override {item!r}: {'.'.join(parts[:j + 1])!r} is {entry!r}, not a mapping")
            entry[parts[-1]] = value
            return parts[:i + 1], new
    return parts, value


def to_dict(cfg: Any) -> Any:
    """The config as plain YAML-friendly containers (dicts, lists, scalars)."""
    if dataclasses.is_dataclass(cfg) and not isinstance(cfg, type):
        return {f.name: to_dict(getattr(cfg, f.name)) for f in dataclasses.fields(cfg)}
    if isinstance(cfg, (list, tuple)):
        return [to_dict(v) for v in cfg]
    if isinstance(cfg, dict):
        return {k: to_dict(v) for k, v in cfg.items()}
    return cfg


def save_config(cfg: Any, path: str | os.PathLike) -> Path:
    """Write the resolved config as YAML, atomically (temporary file + rename); returns the path."""
    text = yaml.safe_dump(to_dict(cfg), sort_keys=False)
    with atomic_write(path, "w") as f:
        f.write(text)
    return Path(path)


def field_docs(cls: type, prefix: str = "") -> dict[str, str]:
    """The attribute docstring of every field, nested dataclasses included, by dotted key."""
    docs: dict[str, str] = {}
    own = _attribute_docstrings(cls)
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        key = f"{prefix}{f.name}"
        docs[key] = own.get(f.name, "")
        sub = hints.get(f.name)
        if dataclasses.is_dataclass(sub):
            docs.update(field_docs(sub, prefix=f"{key}."))
    return docs


def config_help(cls: type, width: int = 100) -> str:
    """Help text listing every dotted key with its type, default and docstring (for ``--help``)."""
    leaves = _leaves(cls())
    lines = []
    for key, doc in field_docs(cls).items():
        if key not in leaves:  # a nested dataclass: its fields follow
            continue
        hint, default = leaves[key]
        head = f"  {key}: {_type_name(hint)} = {to_dict(default)!r}"
        lines.append(head)
        if doc:
            lines.extend(textwrap.wrap(doc, width=width, initial_indent="      ", subsequent_indent="      "))
    return "\n".join(lines)


def _merge(cfg: T, data: Any, prefix: str) -> T:
    cls = type(cfg)
    where = f"config key {prefix.rstrip('.')!r}" if prefix else "the config"
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: expected a mapping of {cls.__name__} fields, got {data!r}")
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    changes = {}
    for key, value in data.items():
        dotted = f"{prefix}{key}"
        if key not in names:
            raise ConfigError(f"unknown config key {dotted!r}; valid keys{' under ' + repr(prefix.rstrip('.')) if prefix else ''}: "
                              f"{', '.join(names)}")
        hint = hints[key]
        if dataclasses.is_dataclass(hint):
            changes[key] = _merge(getattr(cfg, key), value, f"{dotted}.")
        else:
            changes[key] = _coerce(value, hint, dotted)
    return dataclasses.replace(cfg, **changes)


def _coerce(value: Any, hint: Any, key: str) -> Any:
    """``value`` checked against the type ``hint`` (ints widen to float, lists to tuples)."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if hint is Any:
        return value
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _coerce(value, arg, key)
            except ConfigError:
                pass
        raise _type_error(key, hint, value)
    if origin is typing.Literal:
        if value in args:
            return value
        raise ConfigError(f"config key {key!r}: expected one of {', '.join(map(repr, args))}, got {value!r}")
    if origin in (list, tuple):
        if not isinstance(value, (list, tuple)):
            raise _type_error(key, hint, value)
        if origin is tuple and args and args[-1] is not Ellipsis:
            if len(value) != len(args):
                raise _type_error(key, hint, value)
            return tuple(_coerce(v, a, f"{key}[{i}]") for i, (v, a) in enumerate(zip(value, args)))
        item = args[0] if args else Any
        items = [_coerce(v, item, f"{key}[{i}]") for i, v in enumerate(value)]
        return tuple(items) if origin is tuple else items
    if origin is dict:
        if not isinstance(value, dict):
            raise _type_error(key, hint, value)
        kt, vt = args if args else (Any, Any)
        return {_coerce(k, kt, key): _coerce(v, vt, f"{key}.{k}") for k, v in value.items()}
    if hint is bool:
        if isinstance(value, bool):
            return value
        raise _type_error(key, hint, value)
    if hint is float:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
        if isinstance(value, str):  # YAML 1.1 reads 1e-5 (no dot) as a string
            try:
                return float(value)
            except ValueError:
                pass
        raise _type_error(key, hint, value)
    if hint is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
        raise _type_error(key, hint, value)
    if hint is str:
        if isinstance(value, str):
            return value
        raise _type_error(key, hint, value)
    if isinstance(hint, type) and isinstance(value, hint):
        return value
    raise _type_error(key, hint, value)


def _type_error(key: str, hint: Any, value: Any) -> ConfigError:
    return ConfigError(f"config key {key!r}: expected {_type_name(hint)}, got {value!r} ({type(value).__name__})")


def _type_name(hint: Any) -> str:
    if isinstance(hint, type) and not typing.get_args(hint):
        return hint.__name__
    return str(hint).replace("typing.", "")


def _attribute_docstrings(cls: type) -> dict[str, str]:
    """Docstrings written under annotated class attributes, for ``cls`` and its dataclass bases."""
    docs: dict[str, str] = {}
    for klass in reversed(cls.__mro__):
        if klass is object or not dataclasses.is_dataclass(klass):
            continue
        try:
            source = textwrap.dedent(inspect.getsource(klass))
        except (OSError, TypeError):
            continue
        body = ast.parse(source).body[0].body
        for node, nxt in zip(body, body[1:] + [None]):
            if (isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name)
                    and isinstance(nxt, ast.Expr) and isinstance(nxt.value, ast.Constant)
                    and isinstance(nxt.value.value, str)):
                docs[node.target.id] = inspect.cleandoc(nxt.value.value)
    return docs


def _leaves(cfg: Any, prefix: str = "") -> dict[str, tuple[Any, Any]]:
    """(type hint, value) of every non-dataclass field, by dotted key."""
    out: dict[str, tuple[Any, Any]] = {}
    hints = typing.get_type_hints(type(cfg))
    for f in dataclasses.fields(cfg):
        value = getattr(cfg, f.name)
        if dataclasses.is_dataclass(hints[f.name]):
            out.update(_leaves(value, f"{prefix}{f.name}."))
        else:
            out[f"{prefix}{f.name}"] = (hints[f.name], value)
    return out
