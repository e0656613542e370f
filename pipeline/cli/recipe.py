"""What the training recipes share after hydra has composed the config: train, fly the evaluation mission, report."""

from __future__ import annotations

from omegaconf import DictConfig

from modules import make_policy
from pipeline.evaluation.greedy import evaluate_training
from pipeline.evaluation.mission import run_mission
from pipeline.evaluation.plots import route_map, training_curves, write_gif
from pipeline.evaluation.protocol import write_mission_json
from pipeline.training.build import Training
from pipeline.training.run_config import MainConfig, main_config
from pipeline.training.train import train


def command_line_overrides() -> list[str]:
    """The command line's overrides (applied on top of a resumed run's saved config): `run_recipe`'s, or hydra's
    where `@hydra.main` composed the config (a command line with hydra's flags)."""
    from hydra.core.hydra_config import HydraConfig

    from pipeline.cli.command_line import RECIPE_OVERRIDES

    return list(HydraConfig.get().overrides.task) if HydraConfig.initialized() else list(RECIPE_OVERRIDES)


WHY_DEFAULT = ("DDQN* is the default: EDDQN's negated bootstrap (Eq. eddqn) values every next state as an "
               "opponent's move and does not learn to navigate (docs/results.md); algo=eddqn runs it as written")


def _fmt(value, spec: str) -> str:
    """A summary figure, or '-' when the run finished no episode (e.g. a tiny train.max_frames)."""
    return "-" if value is None else format(value, spec)


PLAN_ONLY = ("its Q-values are the plan's return over m̂ and the camera's predictions, with no learned correction "
             "(algo.plan_residual=0): the Q-loss trains no weight and the Q-learning variants fly alike; "
             "algo.plan_residual=1 or algo.plan_prior=false learns them")


def first_line(config: MainConfig) -> str:
    """What this run trains, with which settings, why the default algorithm is what it is, and whether the Q-loss
    trains anything (not under the default plan prior, which has no correction)."""
    name, setting = config.algo.name, config.setting
    why = f"; {WHY_DEFAULT}" if name == "ddqn" else ""
    network = config.algo.network()
    plan_only = f"; {PLAN_ONLY}" if network.plan_prior and network.plan_residual == 0 else ""
    return f"canopy: training {name} with the {setting} settings{why}{plan_only}"


def start_training(cfg: DictConfig | MainConfig) -> Training:
    """Say what this run trains, train (pipeline/training/train.py), then the greedy evaluation on an unseen forest;
    raises what `command_line.RUN_ERRORS` names for a bad config, a collector worker that failed or training that
    diverged. `cfg` is the composed config, or the recipe's `MainConfig` typed from it. The run directory stays
    locked until `Training.close`, after `report_training`."""
    config = cfg if isinstance(cfg, MainConfig) else main_config(cfg)  # typed once
    if not config.resume:
        print(first_line(config), flush=True)
    t = train(config, command_line_overrides())
    try:
        evaluate_training(t)
    except BaseException:
        t.close()
        raise
    return t


def report_training(t: Training) -> None:
    """Training curves, the evaluation mission (mission.json, its route, a GIF) and the run's summary lines."""
    run, summary = t.run, t.run.read_summary()
    training_curves(t.run.read_metrics(), run.path / "training_curves.png")

    ev = t.config.evaluation
    # The same network acting as in the paper's missions: ε = 0.05 and the action-control correction. A network
    # trained with a masked greedy never fitted its invalid moves' Q-values, so it also acts masked here (and the
    # correction then never fires); the paper's unmasked argmax comes with settings=paper.
    agent = t.agent
    policy = make_policy(agent.actor, epsilon=agent.learner_cfg.epsilon_mission, correction=ev.correction,
                         greedy_masked=agent.learner_cfg.greedy_masked, action_spec=agent.action_spec)
    frames: list | None = [] if ev.video else None
    update = agent.update_step() if ev.learn else None
    clear = agent.env_factory.with_env(weather="none")  # F100 is a clear-weather mission, whatever training's weather
    report = run_mission(clear, policy, distance=ev.mission_distance,
                         max_decision_maps=ev.max_decision_maps, seed=t.config.seed, update=update,
                         frames_before=int(t.state.frames), frames=frames, progress=t.config.run.progress,
                         label=f"evaluation mission F{ev.mission_distance:.0f}", loop_limit=ev.loop_limit,
                         retarget_failed=ev.retarget_failed, retarget_stalled=ev.retarget_stalled)
    route_map(report, report.truth, run.path / "mission_route.png")
    write_mission_json(run.path / "mission.json", report, f"F{report.distance:.0f}", agent.algo)
    if frames:
        gif = write_gif(frames[:600], run.path / "mission.gif")
        t.logger.log_video_file("mission/video", gif, t.state.frames)
    t.logger.log_scalars({f"mission/{k}": float(v) for k, v in report.row().items()}, t.state.frames)
    t.logger.finish()

    print(f"run directory: {run.path}")
    reached = "reached" if summary["reached_criterion"] else "not reached"
    print(f"training: {summary['episodes']} episodes, {summary['completed']} completed, steps avg "
          f"{_fmt(summary['steps_avg'], '.2f')}, reward avg {_fmt(summary['reward_avg'], '.3f')}, "
          f"{summary['env_steps']} env steps, "
          f"{summary['updates']} updates, {summary['time_s']:.0f} s; criterion "
          f"({summary['success_streak_target']} in a row) {reached}"
          f" (best streak {summary['best_streak']})")
    if summary.get("evaluation"):
        e = summary["evaluation"]
        ratio = "-" if e["path_ratio"] is None else f"{e['path_ratio']:.2f}"
        print(f"evaluation (greedy, unseen forest seed {e['world_seed']}): success {e['success_rate']:.1%} over "
              f"{e['episodes']} decision maps, {e['steps_mean']:.1f} steps vs {_fmt(e['optimal_steps_mean'], '.1f')} "
              "optimal, "
              f"path ratio {ratio}")
    print(f"mission F{report.distance:.0f}: {'success' if report.success else 'failed'} after "
          f"{report.decision_maps} decision maps, {report.steps} steps; obstacles {report.obstacles}, predictions "
          f"{report.predictions}, corrections {report.corrections}, random {report.random}")
    names = sorted(p.name for p in run.path.iterdir() if not p.name.startswith("."))  # not the lock file
    print(f"files: {', '.join(names)}")
