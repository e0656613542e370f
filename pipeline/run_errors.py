"""The two ways a run stops short that a recipe reports as one line (exit 3), defined apart from the code that
raises them (`pipeline.collection.collector_guard`, `pipeline.training.checkpoint`), so that the recipes'
error handling (`pipeline.cli.command_line`) is in place before torch loads: a bad value on the command line is
refused in about a second."""

from __future__ import annotations


class CollectorError(RuntimeError):
    """A collector worker failed or stopped answering; the message is one line for the user."""


class TrainingDiverged(RuntimeError):
    """The live weights are no longer finite; the last good checkpoint was kept."""
