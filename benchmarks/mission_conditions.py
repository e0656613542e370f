"""Between the frozen F100 of `benchmarks/planning_gap.py` and the protocol's Test I: one trained model flown in
each of sim mode × learning online, the other conditions the protocol's.

`planning_gap.py` flies a model frozen in computer-vision mode (the UAV teleported from cell to cell); Test I of
`recipes/paper_tables.py` flies it in multirotor mode (the physics: the frame of a flying, tilting UAV) and learning
online (an update per decision map, the model carried on). This flies each pair under the standard preset's rules
(200 decision maps, the 50-minute flight budget, `retarget_stalled`; `--preset`), over several mission seeds (the
ε-draws; Test I of job <algo>-<s> flies seed s), every flight from the model the run saved:

    python benchmarks/mission_conditions.py runs/<run> [runs/<run2> ...] --seeds 0,1,2,3,4 [--json out.json]
    python benchmarks/mission_conditions.py runs/<run> --conditions multirotor/learn --mission F400

Prints each flight's SPL and failed decision maps and each condition's mean. SPL and maps are the figures: they do
not depend on the CPU.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from envs.config import MODES
from pipeline.cli.command_line import compose_recipe
from pipeline.cli.tables_recipe import tables_settings
from pipeline.evaluation.jobs import MissionRules, flight
from pipeline.evaluation.mission import mission_spec
from pipeline.training.agent import AGENT_COMPONENTS, load_agent
from pipeline.training.run_config import RECIPE_CONFIG_DIR

CONDITIONS = ("computer_vision/frozen", "multirotor/frozen", "computer_vision/learn", "multirotor/learn")


def preset_rules(name: str) -> MissionRules:
    """The mission rules of `preset=<name>`, composed and typed as recipes/paper_tables.py reads them."""
    return tables_settings(compose_recipe(RECIPE_CONFIG_DIR, "paper_tables", [f"preset={name}"])).preset.mission


def fly_condition(run: str, condition: str, mission: str, seed: int, rules: MissionRules) -> dict:
    """One flight from the run's saved model; a learning flight reads the learner and replay too."""
    mode, learning = condition.split("/")
    if mode not in MODES or learning not in ("frozen", "learn"):
        raise ValueError(f"a condition is <computer_vision|multirotor>/<frozen|learn>; got {condition!r}")
    learn = learning == "learn"
    _, agent = load_agent(run, AGENT_COMPONENTS if learn else ("loss",))
    r = flight(agent, mission_spec(mission), rules, mode=mode, seed=seed, learn=learn)
    return {"success": r.success, "spl": r.spl, "steps": r.steps, "decision_maps": r.decision_maps,
            "failed_maps": r.failed_maps, "blocked": len(r.blocked), "collisions": r.collisions}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", help="training run directories")
    parser.add_argument("--mission", default="F100")
    parser.add_argument("--seeds", type=lambda v: [int(s) for s in v.split(",")], default=[0, 1, 2, 3, 4])
    parser.add_argument("--conditions", type=lambda v: v.split(","), default=list(CONDITIONS),
                        help="mode/learning pairs, e.g. multirotor/learn,computer_vision/frozen")
    parser.add_argument("--preset", default="standard", help="the mission rules of recipes/config/preset/<preset>")
    parser.add_argument("--json", default=None, help="write every flight here")
    args = parser.parse_args()
    rules = preset_rules(args.preset)
    print(f"{args.mission}, seeds {args.seeds}, rules of preset {args.preset}: {rules}", flush=True)
    results: dict[str, dict[str, list[dict]]] = {}
    for run in args.runs:
        results[run] = {}
        for condition in args.conditions:
            flights = [fly_condition(run, condition, args.mission, s, rules) for s in args.seeds]
            results[run][condition] = flights
            spl = [f["spl"] for f in flights]
            print(f"{run}  {condition:22s}  SPL {' '.join(f'{x:.3f}' for x in spl)}  mean {sum(spl) / len(spl):.3f}  "
                  f"failed maps {' '.join(str(f['failed_maps']) for f in flights)}", flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=1) + "\n")


if __name__ == "__main__":
    main()
