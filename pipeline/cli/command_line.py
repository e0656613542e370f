"""What the recipes (recipes/*.py, the only code that ends the process) share to turn errors into one line and an
exit status: 2 for a bad config, checkpoint or run directory, 3 for a run that stopped (a collector worker failed,
training diverged). Library code raises; a recipe catches what `exit_status` knows and ends with `end_process`.

`run_recipe` composes a recipe's config once, through hydra's compose API, so that hydra's own refusals (a key that
is not in the config, a group option that does not exist, an override it cannot parse) are one line and exit 2
like every other config error, instead of a paragraph with a pointer to HYDRA_FULL_ERROR; the recipe's function
then runs on that config, without `@hydra.main` composing it a second time.

Only plain `key=value` overrides are composed here: with hydra's flags (`--help`, `--cfg job`, `-m`, ...) or
`hydra.*` overrides the command line goes to `@hydra.main` untouched.
"""

from __future__ import annotations

import logging.config
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import NoReturn

from pipeline.run_errors import CollectorError, TrainingDiverged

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
    guard = sys.modules.get("pipeline.collection.collector_guard")  # none stranded where no collector was built
    if guard is not None and guard.stranded_threads():
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(status)
    sys.exit(status)


def compose_recipe(config_dir: str | Path, config_name: str, overrides: Sequence[str] = ()):
    """`config_name` composed with `overrides`, every refusal one line (`pipeline.training.config_schema`), with
    the recipes' schemas registered."""
    return _compose_checked(config_dir, config_name, overrides)[0]


def _compose_checked(config_dir: str | Path, config_name: str, overrides: Sequence[str]):
    from pipeline.training import run_config  # registers the main job's schema
    from pipeline.training.config_schema import compose_checked

    if config_name != run_config.CONFIG_NAME:
        import pipeline.cli.schemas  # noqa: F401  (registers the other recipes'; they import the evaluation, torch)

    return compose_checked(config_dir, config_name, overrides)


def check_command_line(config_dir: str | Path, config_name: str, argv: Sequence[str] | None = None):
    """`config_name` composed from `config_dir` with the command line's overrides (`argv`, default
    `sys.argv[1:]`), and those overrides as the schema reads them (`config_schema.typed_overrides`); hydra's
    refusal is a ValueError of one line. None where hydra's own flags (`--help`, `--cfg job`, `-m`, `hydra.*`)
    leave the command line to hydra, or inside a running hydra app."""
    args = list(sys.argv[1:] if argv is None else argv)
    if any(a.startswith("-") or a.lstrip("+~").startswith("hydra") for a in args):
        return None
    from hydra.core.global_hydra import GlobalHydra

    if GlobalHydra.instance().is_initialized():
        return None
    return _compose_checked(config_dir, config_name, args)


RECIPE_OVERRIDES: list[str] = []
"""The overrides `run_recipe` composed this process's config with (as the schema reads them, see
`config_schema.typed_overrides`); a resumed run puts them on top of its saved config. Empty in-process."""


def run_recipe(main: Callable[[], None], config_dir: str | Path, config_name: str) -> None:
    """A recipe's `__main__`: the config composed once, every refusal one line (exit 2), then `main` (the
    `@hydra.main` function) run on it. With hydra's own flags, hydra composes and runs `main` itself."""
    try:
        composed = check_command_line(config_dir, config_name)
    except ValueError as err:
        end_process(exit_status(err))
    if composed is None:
        main()
        return
    cfg, RECIPE_OVERRIDES[:] = composed
    logging.config.dictConfig(QUIET_LOGGING)  # what @hydra.main does with the recipes' hydra/job_logging: disabled
    main.__wrapped__(cfg)  # the function under @hydra.main, which would compose the same config again


QUIET_LOGGING = {"version": 1, "root": {"level": "ERROR"}, "disable_existing_loggers": True}
"""hydra's `job_logging: disabled` (hydra/conf/hydra/job_logging/disabled.yaml), which every recipe's YAML picks: no
library's INFO lines (torchrl's storage messages) on the recipe's stdout."""
