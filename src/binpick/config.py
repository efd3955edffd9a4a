"""Frozen-dataclass configurations as resolved JSON.

Every configuration in binpick is a frozen dataclass that lives next to the code it configures
(``Intrinsics`` in :mod:`binpick.camera`, ``Bin`` in :mod:`binpick.workspace`, ...).  This module
turns any of them into plain JSON and back, strictly: an unknown key, a missing required key or
a value of the wrong shape is a :class:`ConfigError` that names the file and the field.  That is
what lets users bring their own gripper, camera and bin as small JSON files, and what lets every
dataset, checkpoint and result carry the exact configuration that produced it.
"""

from __future__ import annotations

import dataclasses
import json
import os
import types
import typing
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from .errors import ConfigError

__all__ = ["ConfigError", "to_dict", "from_dict", "replaced", "replaced_from_text", "load", "save", "dumps"]

T = TypeVar("T")


def to_dict(config: Any) -> Any:
    """Plain JSON-able structure of a dataclass (recursively); tuples and arrays become lists."""
    if dataclasses.is_dataclass(config) and not isinstance(config, type):
        return {f.name: to_dict(getattr(config, f.name)) for f in dataclasses.fields(config)}
    if isinstance(config, (tuple, list)):
        return [to_dict(v) for v in config]
    if isinstance(config, np.ndarray):
        return config.tolist()
    if isinstance(config, np.generic):
        return config.item()
    if isinstance(config, dict):
        return {str(k): to_dict(v) for k, v in config.items()}
    return config


def _convert(value: Any, hint: Any, where: str) -> Any:
    """``value`` (parsed JSON) as the type ``hint`` says, strictly; ``where`` names it in errors."""
    origin = typing.get_origin(hint)
    if hint is Any:
        return value
    if hint is np.ndarray:
        return _to_array(value, where)
    if origin in (typing.Union, types.UnionType):
        return _to_union(value, hint, where)
    if dataclasses.is_dataclass(hint):
        if not isinstance(value, dict):
            raise ConfigError(f"{where}: expected an object for {hint.__name__}, got {value!r}")
        return from_dict(hint, value, where)
    if origin is tuple:
        return _to_tuple(value, typing.get_args(hint), where)
    if origin in (list, typing.List):
        args = typing.get_args(hint)
        return [_convert(v, args[0] if args else Any, f"{where}[{i}]") for i, v in enumerate(value)]
    if origin in (dict, typing.Dict):
        return dict(value)
    if hint in _SCALARS:
        return _to_scalar(value, hint, where)
    return value


def _to_array(value: Any, where: str) -> np.ndarray:
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(f"{where}: expected a numeric array, got {value!r}") from None


def _to_union(value: Any, hint: Any, where: str) -> Any:
    """The first option of ``hint`` (``X | Y | None``) that ``value`` fits."""
    args = typing.get_args(hint)
    if value is None and type(None) in args:
        return None
    errors = []
    for option in args:
        if option is type(None):
            continue
        try:
            return _convert(value, option, where)
        except ConfigError as error:
            errors.append(str(error))
    raise ConfigError(f"{where}: {value!r} fits none of {hint}: {'; '.join(errors)}")


def _to_tuple(value: Any, args: tuple, where: str) -> tuple:
    if not isinstance(value, (list, tuple)):
        raise ConfigError(f"{where}: expected a list, got {value!r}")
    if len(args) == 2 and args[1] is Ellipsis:
        return tuple(_convert(v, args[0], f"{where}[{i}]") for i, v in enumerate(value))
    if args and len(args) != len(value):
        raise ConfigError(f"{where}: expected {len(args)} values, got {len(value)}")
    return tuple(_convert(v, a, f"{where}[{i}]") for i, (v, a) in enumerate(zip(value, args)))


_SCALARS = {float: "a number", int: "an integer", bool: "true or false", str: "a string"}
"""JSON scalar types and how an error names them."""


def _to_scalar(value: Any, hint: type, where: str) -> Any:
    """``value`` as float, int (an integral float is accepted), bool or str; no other coercion."""
    if hint is float and isinstance(value, (int, float)) and not isinstance(value, bool):
        return float(value)
    if hint is int and not isinstance(value, bool):
        if isinstance(value, int):
            return value
        if isinstance(value, float) and value.is_integer():
            return int(value)
    if hint in (bool, str) and isinstance(value, hint):
        return value
    raise ConfigError(f"{where}: expected {_SCALARS[hint]}, got {value!r}")


def from_dict(cls: type[T], data: dict, where: str | None = None) -> T:
    """Build dataclass ``cls`` from a dictionary, strictly (see the module docstring).

    Missing keys take the field's default; a missing key without default, or an unknown key, is a
    ConfigError.  Validation in the dataclass's ``__post_init__`` (ValueError) is re-raised as a
    ConfigError with the location prepended.
    """
    where = where or cls.__name__
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: expected an object, got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ConfigError(f"{where}: unknown key(s) {unknown}; allowed: {sorted(fields)}")
    kwargs = {}
    for name, field in fields.items():
        if name in data:
            kwargs[name] = _convert(data[name], hints[name], f"{where}.{name}")
        elif field.default is dataclasses.MISSING and field.default_factory is dataclasses.MISSING:
            raise ConfigError(f"{where}: missing required key {name!r}")
    try:
        return cls(**kwargs)
    except (ValueError, TypeError) as error:  # the dataclass's own validation (ConfigError is a ValueError)
        raise ConfigError(f"{where}: {error}") from error


def replaced(config: T, changes: dict, where: str | None = None) -> T:
    """``config`` (a dataclass instance) with the fields in ``changes`` replaced, checked as strictly
    as :func:`from_dict` (unknown keys, wrong types and failed validation are ConfigErrors)."""
    return from_dict(type(config), {**to_dict(config), **changes}, where)


def replaced_from_text(config: T, items: dict[str, str], where: str | None = None) -> T:
    """:func:`replaced` with values given as text (``KEY=VALUE`` options of a script): each value is
    read as JSON where it parses (``0.1``, ``true``), else taken as a string (``median``)."""

    def value(text: str) -> Any:
        try:
            return json.loads(text)
        except ValueError:
            return text

    return replaced(config, {key: value(text) for key, text in items.items()}, where)


def dumps(config: Any) -> str:
    """Indented JSON text of a configuration (see :func:`to_dict`)."""
    return json.dumps(to_dict(config), indent=2, sort_keys=False) + "\n"


def save(config: Any, path: str | os.PathLike) -> Path:
    """Write the resolved configuration as JSON, atomically (write to a temp file, then rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_name(path.name + ".tmp")
    temporary.write_text(dumps(config))
    os.replace(temporary, path)
    return path


def load(cls: type[T], path: str | os.PathLike) -> T:
    """Read dataclass ``cls`` from a JSON file; errors name the file."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such file") from None
    except ValueError as error:  # JSONDecodeError, or bytes that are not UTF-8 text at all
        raise ConfigError(f"{path}: not valid JSON ({error})") from None
    return from_dict(cls, data, where=str(path))
