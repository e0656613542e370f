"""Time to the paper's criterion (50 consecutive successful decision maps) for the main recipe's defaults.

Runs the training loop of `recipes/eddqn_forest.py` (no mission) with a wall-time cap and prints wall time, env
steps and updates to the criterion (or how far it got), and where the time went: the env's and the learner's
share, per env step and per update.

    python benchmarks/time_to_solve.py                       # the main job's defaults (DDQN*), 20 minute cap
    python benchmarks/time_to_solve.py --seeds 0,1,2 env.render=false algo.image_branch=false   # grid-only
    python benchmarks/time_to_solve.py --minutes 5 algo=eddqn settings=paper
"""

from __future__ import annotations

import argparse
import csv
import json
import tempfile
from pathlib import Path

from pipeline.training.run_config import compose_main
from pipeline.training.train import train


def run_once(seed: int, minutes: float, overrides: list[str]) -> dict:
    run_dir = Path(tempfile.mkdtemp(prefix=f"time-to-solve-{seed}-")) / "run"
    t = train(compose_main(["logger=none", f"train.max_minutes={minutes}", f"seed={seed}", f"run.dir={run_dir}",
                            *overrides]))
    s = json.loads(t.run.summary_json.read_text())
    with open(t.run.metrics_csv) as f:
        rows = list(csv.DictReader(f))
    report(s, rows, t.run.path)
    return s


def report(s: dict, rows: list[dict], path: Path) -> None:
    last = rows[-50:]
    collect, learn = s["collect_time_s"], s["learn_time_s"]
    print(f"algo {s['algo']} seed {s['seed']} ({s['setting']} settings, {s['precision']}): criterion "
          f"{'REACHED' if s['reached_criterion'] else 'not reached'} (best streak {s['best_streak']} of "
          f"{s['success_streak_target']})")
    print(f"wall time {s['time_s'] / 60:.1f} min, env steps {s['env_steps']}, updates {s['updates']}, "
          f"episodes {s['episodes']}")
    if s["reached_criterion"]:
        at = next((float(r["wall_time"]) for r in rows if int(r["frames"]) >= s["env_steps_to_criterion"]), None)
        when = "" if at is None else f" in {at / 60:.1f} min"
        print(f"to the criterion: {s['env_steps_to_criterion']} env steps, {s['updates_to_criterion']} updates{when}"
              f" (then on to train.min_frames)")
    print(f"time: collection (env + acting policy) {collect:.0f} s = {collect / max(s['time_s'], 1e-9):.0%}, "
          f"learning {learn:.0f} s = {learn / max(s['time_s'], 1e-9):.0%}")
    print(f"per env step {1e3 * collect / max(s['env_steps'], 1):.1f} ms, per update "
          f"{1e3 * learn / max(s['updates'], 1):.1f} ms")
    if last:
        print(f"last {len(last)} episodes: success {sum(int(r['success']) for r in last) / len(last):.0%}, "
              f"steps avg {sum(int(r['steps']) for r in last) / len(last):.1f}, "
              f"reward avg {sum(float(r['reward']) for r in last) / len(last):.2f}")
    e = s.get("evaluation")
    if e:
        print(f"greedy evaluation on forest seed {e['world_seed']}: success {e['success_rate']:.1%} over "
              f"{e['episodes']} decision maps, path ratio {e['path_ratio']}")
    print(f"run directory: {path}", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=20.0, help="wall-time cap per seed (the issue's goal: 20)")
    parser.add_argument("--seeds", type=lambda v: [int(x) for x in v.split(",")], default=[0],
                        help="run seeds, comma-separated (0,1,2), one run each")
    parser.add_argument("overrides", nargs="*", help="hydra overrides for the recipe, e.g. algo=ddqn")
    args = parser.parse_args()
    summaries = [run_once(seed, args.minutes, list(args.overrides)) for seed in args.seeds]
    if len(summaries) > 1:
        print("\nseed | reached | wall min | env steps | updates | best streak | eval success | path ratio")
        for s in summaries:
            e = s.get("evaluation") or {}
            print(f"{s['seed']} | {s['reached_criterion']} | {s['time_s'] / 60:.1f} | {s['env_steps']} | "
                  f"{s['updates']} | {s['best_streak']} | {e.get('success_rate')} | {e.get('path_ratio')}")
        reached = sum(bool(s["reached_criterion"]) for s in summaries)
        print(f"reached the criterion: {reached} of {len(summaries)}")


if __name__ == "__main__":
    main()
