"""Command-line overrides checked before hydra runs a recipe, so that hydra's own refusals (a key that is not in
the config, a group option that does not exist, an override it cannot parse) are one line and exit 2 like every
other config error, instead of a paragraph with a pointer to HYDRA_FULL_ERROR.

Only plain `key=value` overrides are checked: with hydra's flags (`--help`, `--cfg job`, `-m`, ...) or `hydra.*`
overrides the command line goes to hydra untouched.
"""

from __future__ import annotations

import re
import sys
from collections.abc import Sequence
from pathlib import Path

CONFIG_DIR = Path(__file__).resolve().parents[1] / "recipes" / "config"


def hydra_error_line(err: BaseException) -> str:
    """One line for an error hydra raises while composing a config."""
    text = str(err)
    override = re.match(r"Could not override '([^']+)'", text)
    if override:
        cause = str(err.__cause__ or "")
        key = override.group(1)
        if "not in struct" in cause:
            add = re.search(r"use (\+\S+)", text)
            hint = f"; a new key is added with {add.group(1)}" if add else ""
            return f"{key} is not a key of the config{hint}"
        return f"cannot override {key}: {cause.splitlines()[0] if cause else text.splitlines()[0]}"
    missing = re.search(r"Could not find '([^'/]+)/([^']+)'", text)
    if missing:
        group, option = missing.groups()
        options = re.findall(r"^\t(\S+)$", text.split("Config search path")[0], flags=re.MULTILINE)
        allowed = f"; allowed: {', '.join(options)}" if options else ""
        return f"{group}={option} is not an option of {group}{allowed}"
    lines = [line.strip() for line in text.splitlines() if line.strip() and "HYDRA_FULL_ERROR" not in line]
    return "; ".join(lines[:2]) if lines else type(err).__name__


def check_command_line(config_name: str, argv: Sequence[str] | None = None) -> None:
    """Compose `config_name` with the command line's overrides; on hydra's refusal print one line and exit 2."""
    args = list(sys.argv[1:] if argv is None else argv)
    if any(a.startswith("-") or a.lstrip("+~").startswith("hydra") for a in args):
        return
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from hydra.errors import HydraException

    if GlobalHydra.instance().is_initialized():
        return
    try:
        with initialize_config_dir(str(CONFIG_DIR), version_base="1.3"):
            compose(config_name, overrides=args)
    except HydraException as err:
        print(f"error: {hydra_error_line(err)}", file=sys.stderr)
        sys.exit(2)
