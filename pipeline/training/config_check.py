"""Config values checked against what they may be, before anything is built: one line naming the key, the value
and what is allowed, for a wrong type as much as for a value out of range.

The typed dataclasses (`EnvConfig`, `LearnerConfig`, `NetworkConfig`, `TrainSettings`, the recipes' schemas)
check their ranges; what they cannot do is survive a value of the wrong type (`learner.gamma=abc` compared with 0.0
is a TypeError deep in `__post_init__`). `build` checks each value against its field's annotation first, then
constructs, and names the config node in front of any field the dataclass's own message starts with (`gamma must
be …` becomes `learner.gamma must be …`). `pipeline.training.config_schema` uses the same wording for hydra's
refusals and the command line's overrides.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from collections.abc import Mapping, Sequence
from typing import Any, TypeVar

from envs.checks import is_int, is_number

T = TypeVar("T")


def unknown_keys(node: str, given: Mapping, allowed: Sequence[str]) -> None:
    """`node`'s keys outside `allowed` fail with the allowed ones named."""
    unknown = sorted(set(given) - set(allowed))
    if unknown:
        where = f"{node} option(s)" if node else "option(s)"
        raise ValueError(f"unknown {where} {', '.join(unknown)}; allowed: {', '.join(sorted(allowed))}")


def check_value(key: str, value: Any, hint: Any) -> None:
    """`value` of config key `key` against a type annotation (bool, int, float, str, X | None, tuple[...],
    list[...], Literal[...], a nested dataclass given as a mapping); other annotations are left to the code that
    reads the value."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        options = [a for a in args if a is not type(None)]
        if value is None and len(options) < len(args):
            return
        if len(options) == 1:
            try:
                check_value(key, value, options[0])
            except ValueError as err:
                text = str(err)
                where = text.find("; got ")
                raise ValueError(text[:where] + " (or null)" + text[where:] if where >= 0 else text) from None
        return
    if hint is bool:
        if not isinstance(value, bool):
            raise ValueError(f"{key} must be true or false; got {value!r}")
    elif hint is int:
        if not is_int(value):
            raise ValueError(f"{key} must be an int; got {value!r}")
    elif hint is float:
        if not is_number(value):
            raise ValueError(f"{key} must be a finite number; got {value!r}")
    elif hint is str:
        if not isinstance(value, str):
            raise ValueError(f"{key} must be a string; got {value!r}")
    elif origin is tuple:
        fixed = [a for a in args if a is not Ellipsis]
        if isinstance(value, (str, bytes)) or not isinstance(value, Sequence) or (
                Ellipsis not in args and len(value) != len(fixed)):
            size = f"{len(fixed)} " if Ellipsis not in args else ""
            raise ValueError(f"{key} must be a list of {size}values; got {value!r}")
        for i, item in enumerate(value):
            check_value(f"{key}[{i}]", item, fixed[0] if Ellipsis in args else fixed[i])
    elif origin is list:
        if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
            raise ValueError(f"{key} must be a list; got {value!r}")
        for i, item in enumerate(value):
            check_value(f"{key}[{i}]", item, args[0] if args else Any)
    elif origin is typing.Literal:
        if value not in args:
            raise ValueError(f"{key} must be one of {', '.join(map(str, args))}; got {value!r}")
    elif dataclasses.is_dataclass(hint) and isinstance(hint, type):
        if isinstance(value, hint):
            return
        if not isinstance(value, Mapping):
            raise ValueError(f"{key} must be a mapping of {hint.__name__} fields; got {value!r}")
        check_fields(hint, value, key)


def check_fields(cls: type, values: Mapping, node: str) -> None:
    """Unknown keys and wrong types of `values` for dataclass `cls`, named `node.field`."""
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    unknown_keys(node.rsplit(".", 1)[-1], values, names)
    for name in names:
        if name in values:
            check_value(f"{node}.{name}" if node else name, values[name], hints[name])


def build_checked(cls: type[T], values: Mapping, node: str, **extra: Any) -> T:
    """`cls(**values, **extra)` after `check_fields`; its own ValueErrors get `node.` in front of the field."""
    check_fields(cls, values, node)
    try:
        return cls(**values, **extra)
    except ValueError as err:
        raise ValueError(prefixed(str(err), node, [f.name for f in dataclasses.fields(cls)])) from None


def prefixed(message: str, node: str, names: Sequence[str]) -> str:
    """`message` with `node.` in front when it starts with one of the field `names` (and is not prefixed yet)."""
    first = message.split(" ", 1)[0]
    return f"{node}.{message}" if node and first in names else message
