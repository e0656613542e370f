"""The recipes' configs as hydra structured configs: each recipe's root dataclass is registered in hydra's
ConfigStore as `<config name>_schema` (the first entry of the YAML's defaults list), so the dataclasses hold the
keys, their types and their defaults, written once, and the YAML only the groups, comments and deltas.

What hydra and OmegaConf would do with a value is looser than what the dataclasses accept (`yes` and `2` become
true, `3` becomes "3"), and their refusals are paragraphs: `check_overrides` checks each command-line override
against its field, and each config-group choice against the group's options, before hydra composes, so that every
refusal is one line naming the key (`pipeline.training.config_check.check_value`'s wording). OmegaConf's own
refusals (a saved config.yaml merged onto the schema) are read by their type and fields, not their wording
(`reworded`). Keys inside an untyped mapping (the collector's options, whose defaults are
`pipeline.collection.collectors.OPTIONS`) are set or added (`++`) and checked by the mapping's own code.
"""

from __future__ import annotations

import dataclasses
import typing
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import UnionType
from typing import Any

from omegaconf import MISSING, DictConfig, OmegaConf

from pipeline.training.config_check import build_checked, check_fields, check_value

SCHEMAS: dict[str, type] = {}
"""Config name (recipes/config/<name>.yaml) -> its root dataclass, filled by `register`."""


def is_node(annotation: Any) -> bool:
    return dataclasses.is_dataclass(annotation) and isinstance(annotation, type)


def schema(root: type) -> DictConfig:
    """`root` as an OmegaConf node hydra can merge the YAML and the overrides into (a frozen dataclass makes a
    read-only node; the record is frozen again once built from it)."""
    node = OmegaConf.structured(root)
    _writable(node)
    return node


def _writable(node: Any) -> None:
    if OmegaConf.is_config(node):
        node._set_flag("readonly", None)
        for key in node.keys() if OmegaConf.is_dict(node) else range(len(node)):
            _writable(node._get_node(key))


def register(config_name: str, root: type) -> None:
    """`root` in hydra's ConfigStore as `<config_name>_schema` (idempotent)."""
    from hydra.core.config_store import ConfigStore

    SCHEMAS[config_name] = root
    ConfigStore.instance().store(name=f"{config_name}_schema", node=schema(root))


def hint(key: str, root: type) -> Any:
    """The annotation of the dotted config `key` in `root` (`learner.gamma` -> float); None for a key the schema
    does not type (inside an untyped mapping such as `collector`, or no key at all)."""
    hints = typing.get_type_hints(root)
    parts = key.split(".")
    for i, part in enumerate(parts):
        if part not in hints:
            return None
        if i == len(parts) - 1:
            return hints[part]
        if not is_node(hints[part]):
            return None
        hints = typing.get_type_hints(hints[part])
    return None


def node_fields(key: str, root: type) -> list[str] | None:
    """The fields of the dataclass node at dotted `key` ('' for the root), or None when it is no typed node."""
    annotation = root if key == "" else hint(key, root)
    return [f.name for f in dataclasses.fields(annotation)] if is_node(annotation) else None


def config_groups(config_dir: str | Path, config_name: str) -> dict[str, list[str]]:
    """The config groups `config_name`'s defaults list chooses from, each with its options (sorted): the YAML files of
    the group's folder in `config_dir`, and the entries registered in hydra's ConfigStore from Python (`settings`)."""
    import yaml
    from hydra.core.config_store import ConfigStore

    defaults = yaml.safe_load((Path(config_dir) / f"{config_name}.yaml").read_text()).get("defaults", [])
    names = [next(iter(d)) for d in defaults if isinstance(d, dict) and not next(iter(d)).startswith("override")]
    repo = ConfigStore.instance().repo
    groups = {}
    for name in names:
        stored = repo.get(name)  # a dict of entries for a group registered from Python
        options = {f.stem for f in (Path(config_dir) / name).glob("*.yaml")}
        options |= {k.removesuffix(".yaml") for k in stored} if isinstance(stored, dict) else set()
        groups[name] = sorted(options)
    return groups


def check_overrides(overrides: Sequence[str], root: type, groups: Mapping[str, Sequence[str]] | None = None
                    ) -> list[str]:
    """Command-line overrides against `root`'s annotations, before hydra applies them: one line naming the key for
    a value of the wrong type or a key its node does not have. Returns them with `+` dropped where the key is the
    schema's already (hydra refuses to add a key that exists; `+env.rewards.visited=-0.04` means to set it), and as
    `++` inside an untyped mapping (`collector.timeout_s=60` sets an option its kind's YAML leaves at its
    default). `groups` (`config_groups`): a choice that is not one of its group's options, or a top-level key
    that is neither a field nor a group, is refused here too."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    parsed = OverridesParser.create().parse_overrides(list(overrides))
    groups = groups or {}
    top = node_fields("", root)
    out = []
    for text, override in zip(overrides, parsed):
        key = override.key_or_group
        if override.package is not None or override.is_delete() or override.is_sweep_override():
            out.append(text)
            continue
        if key in groups:
            choice = _plain(override.value())
            if choice not in groups[key]:
                raise ValueError(f"{key}={choice} is not an option of {key}; allowed: {', '.join(groups[key])}")
            out.append(text)
            continue
        parent, _, leaf = key.rpartition(".")
        names = node_fields(parent, root) if parent else None
        if names is not None and leaf not in names:
            if override.is_add():
                raise ValueError(f"unknown {parent} option(s) {leaf}; allowed: {', '.join(sorted(names))}")
            raise ValueError(f"{key} is not a key of the config; {parent}'s keys: {', '.join(sorted(names))}")
        if not parent and key not in top:
            raise ValueError(f"unknown option(s) {key}; allowed: {', '.join(sorted({*top, *groups}))}")
        annotation = hint(key, root)
        if annotation is not None and not is_node(annotation) and typing.get_origin(annotation) is not dict:
            check_value(key, _plain(override.value()), annotation)
        if override.is_add() and annotation is not None:
            text = text[1:]
        elif not override.is_add() and not override.is_force_add() and _in_mapping(key, root):
            text = "++" + text  # set or add: the mapping's own check (collector.* against its kind) names the key
        out.append(text)
    return out


def _in_mapping(key: str, root: type) -> bool:
    """Whether `key` lies inside an untyped mapping node of `root` (`collector.timeout_s`: the kind's options)."""
    parts = key.split(".")
    return any(typing.get_origin(hint(".".join(parts[:i]), root)) is dict for i in range(1, len(parts)))


def _plain(value: Any) -> Any:
    """An override's parsed value as plain Python (hydra's parser returns its own str subclass for quoted ones)."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_plain(v) for v in value]
    return str(value) if isinstance(value, str) else value


def reworded(err: BaseException, root: type | None) -> str:
    """One line for OmegaConf's refusal of a key or a value of `root`, read from the exception's type and fields: a
    key no node has (`ConfigKeyError`), a value its field cannot hold (`ValidationError`, checked again against the
    field's annotation for canopy's wording)."""
    from omegaconf.errors import ConfigKeyError, ValidationError

    key = getattr(err, "full_key", None) or ""
    first = (str(err).splitlines() or [type(err).__name__])[0]
    if root is not None and isinstance(err, ConfigKeyError):
        parent, _, leaf = key.rpartition(".")
        names = node_fields(parent, root)
        if names is not None:
            where = f"{parent} option(s)" if parent else "option(s)"
            return f"unknown {where} {leaf}; allowed: {', '.join(sorted(names))}"
    annotation = hint(key, root) if key and root is not None else None
    if annotation is not None and isinstance(err, ValidationError) and getattr(err, "value", None) is not None:
        try:
            check_value(key, err.value, annotation)
        except ValueError as bad:
            return str(bad)
    return f"{key}: {first}" if key and not first.startswith(key) else first


def hydra_error_line(err: BaseException, root: type | None = None) -> str:
    """One line for an error hydra raises while composing a config of schema `root`: OmegaConf's refusal under it
    (`reworded`), else hydra's own first lines. The command line's keys, values and group choices were checked
    before (`check_overrides`), so this is what is left: a YAML file's own mistakes, an override hydra cannot parse."""
    from omegaconf.errors import OmegaConfBaseException

    cause = err.__cause__
    if isinstance(cause, OmegaConfBaseException) and getattr(cause, "full_key", None):
        return reworded(cause, root)
    lines = [line.strip() for line in str(err).splitlines() if line.strip() and "HYDRA_FULL_ERROR" not in line]
    return "; ".join(lines[:2]) if lines else type(err).__name__


def typed_overrides(config_name: str, overrides: Sequence[str], config_dir: str | Path | None = None) -> list[str]:
    """`overrides` checked against `config_name`'s registered schema (and, given `config_dir`, its config groups'
    options), `+` dropped from the keys it has."""
    from hydra.errors import HydraException

    root = SCHEMAS.get(config_name)
    if root is None:
        return list(overrides)
    try:
        groups = config_groups(config_dir, config_name) if config_dir is not None else None
        return check_overrides(overrides, root, groups)
    except HydraException as err:  # an override hydra cannot parse
        raise ValueError(hydra_error_line(err, root)) from None


def compose(config_dir: str | Path, config_name: str, overrides: Sequence[str] = ()) -> DictConfig:
    """`config_name` from `config_dir` with `overrides`, composed by hydra (inside a running hydra app on the
    same tree too); every refusal a ValueError of one line naming the key. Its schema must be registered."""
    return compose_checked(config_dir, config_name, overrides)[0]


def compose_checked(config_dir: str | Path, config_name: str, overrides: Sequence[str] = ()
                    ) -> tuple[DictConfig, list[str]]:
    """`compose`'s config, and the overrides as hydra took them (`typed_overrides`: what a resume applies again)."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from hydra.errors import HydraException

    args = typed_overrides(config_name, overrides, config_dir)
    try:
        if GlobalHydra.instance().is_initialized():
            return hydra_compose(config_name, overrides=args), args
        with initialize_config_dir(str(Path(config_dir).resolve()), version_base="1.3"):
            return hydra_compose(config_name, overrides=args), args
    except HydraException as err:
        raise ValueError(hydra_error_line(err, SCHEMAS.get(config_name))) from None


def merged_onto(root: type, *configs: Any) -> DictConfig:
    """`configs` merged onto `root`'s schema in order (a saved config.yaml, then overrides): a key the schema does
    not have, or a value its field cannot hold, is one line naming the key."""
    from omegaconf.errors import OmegaConfBaseException

    try:
        return OmegaConf.merge(schema(root), *configs)
    except OmegaConfBaseException as err:
        raise ValueError(reworded(err, root)) from None


def construct(cls: type, values: Mapping, node: str = "") -> Any:
    """`cls` from a mapping: each value checked against its annotation, nested dataclass fields built from their
    mappings, a list given for a tuple field made a tuple; the dataclass's own ValueErrors name `node.field`."""
    check_fields(cls, values, node)
    hints = typing.get_type_hints(cls)
    values = dict(values)
    for name, value in values.items():
        annotation = hints[name]
        options = typing.get_args(annotation) if typing.get_origin(annotation) in (typing.Union, UnionType) else ()
        if is_node(annotation) and isinstance(value, Mapping):
            values[name] = construct(annotation, value, f"{node}.{name}" if node else name)
        elif isinstance(value, list) and tuple in (typing.get_origin(a) for a in (annotation, *options)):
            values[name] = tuple(value)
    return build_checked(cls, values, node)


def typed(root: type, cfg: Any, required: dict[str, str] | None = None) -> Any:
    """A recipe's config (`cfg`, composed on `root`'s schema) as a `root`: a missing value (`???`) names what to
    give (`required`: key -> an example), every other value checked against its field."""
    values = OmegaConf.to_container(cfg, resolve=True) if OmegaConf.is_config(cfg) else dict(cfg)
    for key, value in values.items():
        if value == MISSING:
            example = (required or {}).get(key, "...")
            raise ValueError(f"{key} is required: add {key}={example} on the command line")
    return construct(root, values)
