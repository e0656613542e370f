"""What the recipes (recipes/*.py, the only code that ends the process) share to turn errors into one line and an
exit status: 2 for a bad config, checkpoint or run directory, 3 for a run that stopped (a collector worker failed,
training diverged). Library code raises; a recipe catches what `exit_status` knows and ends with `end_process`.

Command-line overrides are checked before hydra runs a recipe, so that hydra's own refusals (a key that is not in
the config, a group option that does not exist, an override it cannot parse) are one line and exit 2 like every
other config error, instead of a paragraph with a pointer to HYDRA_FULL_ERROR.

Only plain `key=value` overrides are checked: with hydra's flags (`--help`, `--cfg job`, `-m`, ...) or `hydra.*`
overrides the command line goes to hydra untouched.
"""

from __future__ import annotations

import os
import re
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn

from pipeline.collection.collector_guard import CollectorError, stranded_threads
from pipeline.training.checkpoint import TrainingDiverged

RUN_ERRORS = (ValueError, CollectorError, TrainingDiverged)
"""What a training recipe reports as one line (configuration, checkpoint and run-directory problems; a collector
worker that died or hung, its workers already torn down; NaN/inf loss or weights, the last good checkpoint kept)."""


def exit_status(err: BaseException) -> int:
    """Print `err` as the recipe's one line on stderr; the exit status to end with (3 a run stopped, 2 otherwise)."""
    if isinstance(err, CollectorError):
        print(f"error: {err} (the last checkpoint is untouched: continue with resume=<run directory>)",
              file=sys.stderr)
        return 3
    print(f"error: {err}", file=sys.stderr)
    return 3 if isinstance(err, TrainingDiverged) else 2


def end_process(status: int) -> NoReturn:
    """End the recipe's process with `status`.

    `sys.exit`, unless a collector call was given up on at its deadline and its helper thread still runs (a
    torch.distributed start-up that outlasted `collector.timeout_s`): the interpreter's exit would then destroy
    the C++ threads under it and abort with SIGABRT after the one-line error, so the streams are flushed and the
    process ends with `os._exit` (the workers are already killed; the run directory's lock is the kernel's)."""
    if stranded_threads():
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(status)
    sys.exit(status)


def hydra_error_line(err: BaseException) -> str:
    """One line for an error hydra raises while composing a config (the one place hydra's wording is replaced)."""
    from omegaconf.errors import OmegaConfBaseException

    from pipeline.training.run_config import reworded

    text = str(err)
    cause = err.__cause__
    override = re.match(r"Could not (?:override|append to config)[^']*'([^']+)'", text)
    if isinstance(cause, OmegaConfBaseException) and getattr(cause, "full_key", None):
        return reworded(cause)
    if override:
        key = override.group(1)
        if "already at" in text:
            return f"{key} is a key of the config already: give {key}=... without the +"
        if "not in struct" in str(cause or ""):
            add = re.search(r"use (\+\S+)", text)
            hint = f"; a new key is added with {add.group(1)}" if add else ""
            return f"{key} is not a key of the config{hint}"
        return f"cannot override {key}: {str(cause).splitlines()[0] if cause else text.splitlines()[0]}"
    missing = re.search(r"Could not find '([^'/]+)/([^']+)'", text)
    if missing:
        group, option = missing.groups()
        options = re.findall(r"^\t(\S+)$", text.split("Config search path")[0], flags=re.MULTILINE)
        allowed = f"; allowed: {', '.join(options)}" if options else ""
        return f"{group}={option} is not an option of {group}{allowed}"
    lines = [line.strip() for line in text.splitlines() if line.strip() and "HYDRA_FULL_ERROR" not in line]
    return "; ".join(lines[:2]) if lines else type(err).__name__


def typed_overrides(config_name: str, args: Sequence[str]) -> list[str]:
    """`args` checked against the typed schema of `config_name` where it has one (the main job's `MainConfig`),
    `+` dropped from the keys it has; other recipes' overrides as they are."""
    from hydra.errors import HydraException

    if config_name != "eddqn_forest":
        return list(args)
    from pipeline.training.run_config import check_overrides

    try:
        return check_overrides(args)
    except HydraException as err:  # an override hydra cannot parse
        raise ValueError(hydra_error_line(err)) from None


def compose(config_dir: str | Path, config_name: str, overrides: Sequence[str] = ()):
    """`config_name` from `config_dir` with `overrides`, composed by hydra (inside a running hydra app on the
    same tree too); every refusal a ValueError of one line naming the key."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from hydra.errors import HydraException

    args = typed_overrides(config_name, overrides)
    try:
        if GlobalHydra.instance().is_initialized():
            return hydra_compose(config_name, overrides=args)
        with initialize_config_dir(str(Path(config_dir).resolve()), version_base="1.3"):
            return hydra_compose(config_name, overrides=args)
    except HydraException as err:
        raise ValueError(hydra_error_line(err)) from None


def check_command_line(config_dir: str | Path, config_name: str, argv: Sequence[str] | None = None) -> None:
    """Compose `config_name` from `config_dir` with the command line's overrides (`argv`, default `sys.argv[1:]`,
    which then loses the `+` of keys the schema has, see `typed_overrides`); hydra's refusal is a ValueError of one
    line."""
    args = list(sys.argv[1:] if argv is None else argv)
    if any(a.startswith("-") or a.lstrip("+~").startswith("hydra") for a in args):
        return
    from hydra.core.global_hydra import GlobalHydra

    if GlobalHydra.instance().is_initialized():
        return
    compose(config_dir, config_name, args)
    if argv is None:
        sys.argv[1:] = typed_overrides(config_name, args)
