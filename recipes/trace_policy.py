"""What a trained agent does, step by step: cell, T_cell, the Q-value of each move, the move, its outcome.

    python recipes/trace_policy.py checkpoint=runs/<date>-eddqn-0
    python recipes/trace_policy.py checkpoint=runs/<date>-ddqn-0 epsilon=0 episodes=5 csv=trace.csv

Each episode ends with a summary line (outcome counts, the most-visited cell, greedy vs random moves, how far
apart the valid moves' Q-values are); docs/results.md shows what such a trace told us about a run that did not
reach the criterion.
"""

from __future__ import annotations

import sys
from pathlib import Path

import hydra
from omegaconf import DictConfig

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a checkout without installing, too

from pipeline.cli.command_line import end_process, exit_status, run_recipe  # noqa: E402
from pipeline.cli.schemas import TraceSettings  # noqa: E402
from pipeline.evaluation.policy_trace import format_trace, trace_episodes, write_trace_csv  # noqa: E402
from pipeline.training.agent import load_agent  # noqa: E402
from pipeline.training.config_schema import typed  # noqa: E402

CONFIG_DIR = Path(__file__).resolve().parent / "config"


@hydra.main(config_path="config", config_name="trace_policy", version_base="1.3")
def main(cfg: DictConfig) -> None:
    try:
        settings = typed(TraceSettings, cfg, required={"checkpoint": "runs/<run>"})
        _, agent = load_agent(settings.checkpoint)
        traces = trace_episodes(agent, episodes=settings.episodes, epsilon=settings.epsilon,
                                correction=settings.correction, seed=settings.seed, max_steps=settings.max_steps)
    except ValueError as err:
        end_process(exit_status(err))
    print(format_trace(traces))
    if settings.csv:
        write_trace_csv(traces, Path(settings.csv))
        print(f"trace written to {settings.csv}")


if __name__ == "__main__":
    run_recipe(main, CONFIG_DIR, "trace_policy")
