"""How honest the main job's progress bar is: for finished runs, the ETA the bar would have shown at 5 %, 25 % and
50 % of the training's wall time, against the time that was actually left.

    python benchmarks/progress_eta.py runs/<run> [runs/<run2> ...]

The bar's total is `pipeline.training.train.frames_to_go` (on to `train.min_frames`, then the rest of a 50-streak
at the last 50 episodes' mean length, within the caps); its ETA is taken here at the run's mean rate so far (tqdm
smooths its rate, which moves the figure by the rate's drift, not the total's error). From metrics.csv and
config.yaml alone: a ratio, not a timing of this machine.
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

from pipeline.training.agent import saved_config
from pipeline.training.episodes import EpisodeTracker
from pipeline.training.loop_state import LoopState
from pipeline.training.run_dir import RunDirectory
from pipeline.training.train import frames_to_go

SHARES = (0.05, 0.25, 0.5)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+")
    args = parser.parse_args()
    for run in args.runs:
        settings = saved_config(RunDirectory.existing(run, key="run")).train
        rows = list(csv.DictReader(open(Path(run) / "metrics.csv")))
        total = float(rows[-1]["wall_time"])
        cells = []
        for share in SHARES:
            i = next(k for k, r in enumerate(rows) if float(r["wall_time"]) >= share * total)
            row, recent = rows[i], [int(r["steps"]) for r in rows[max(0, i - settings.success_streak + 1):i + 1]]
            tracker = EpisodeTracker(settings.success_streak, episodes=int(row["episode"]), streak=int(row["streak"]))
            state = LoopState(frames=int(row["frames"]), tracker=tracker)
            elapsed = float(row["wall_time"])
            eta = frames_to_go(settings, state, sum(recent) / len(recent)) * elapsed / state.frames
            left = total - elapsed
            cells.append(f"{share:.0%}: ETA {eta:.0f} s, left {left:.0f} s, ratio {eta / left:.2f}")
        print(f"{run} ({total:.0f} s of training): " + " | ".join(cells))


if __name__ == "__main__":
    main()
