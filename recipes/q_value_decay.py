"""The Q-value decay experiment (Section "Extended Double Deep Q-Network", the DDQN* and EDDQN box plots).

100 synthetic state-action samples, all with the free-cell reward −0.04 and a non-terminal next state, start
from the same network (so the same initial Q-values) for DDQN* and for EDDQN and are updated round after round
with the paper's hyper-parameters; the box plots show the Q-value assigned to the 100 samples per round. The
dashed line is the self-loop fixed point of each target rule: r / (1 − γ) for DDQN*, r / (1 + γ) for EDDQN.

    python recipes/q_value_decay.py [rounds=40] [next_state=same] [logger=wandb]

Writes config.yaml, q_values.csv, summary.json and one PNG per algorithm into the run directory.
"""

from __future__ import annotations

import copy
import csv
import json
import sys
from pathlib import Path

import hydra
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402
from omegaconf import DictConfig, OmegaConf  # noqa: E402
from tensordict import TensorDict  # noqa: E402
from tqdm import tqdm  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a checkout without installing, too

from modules import LearnerConfig, check_algo, make_learner, make_q_network  # noqa: E402
from pipeline.cli.command_line import check_command_line, end_process, exit_status  # noqa: E402
from pipeline.training.agent import learner_config  # noqa: E402
from pipeline.training.config_check import check_config, check_value, unknown_keys  # noqa: E402
from pipeline.training.loggers import RunLogger, check_logger  # noqa: E402
from pipeline.training.run_dir import RunDirectory  # noqa: E402

CONFIG_DIR = Path(__file__).resolve().parent / "config"
NEXT_STATES = ("shuffled", "same")


def synthetic_samples(n: int, reward: float, next_state: str, generator: torch.Generator) -> TensorDict:
    """n transitions between random states (image and decision map in [-1, 1]) that all earn ``reward``."""
    if next_state not in NEXT_STATES:
        raise ValueError(f"next_state must be one of {', '.join(NEXT_STATES)}; got {next_state!r}")
    image = torch.rand(n, 1, 84, 84, generator=generator) * 2 - 1
    decision_map = torch.rand(n, 10, 10, generator=generator) * 2 - 1
    successor = torch.randperm(n, generator=generator) if next_state == "shuffled" else torch.arange(n)
    all_valid = torch.ones(n, 4, dtype=torch.bool)  # a free cell: every move stays in P_a ∪ P_r
    not_done = torch.zeros(n, 1, dtype=torch.bool)
    return TensorDict(
        image=image,
        decision_map=decision_map,
        action_mask=all_valid,
        action=torch.randint(4, (n,), generator=generator),
        next=TensorDict(
            image=image[successor],
            decision_map=decision_map[successor],
            action_mask=all_valid,
            reward=torch.full((n, 1), reward),
            done=not_done,
            terminated=not_done.clone(),
            batch_size=[n],
        ),
        batch_size=[n],
    )


@torch.no_grad()
def assigned_q_values(q_network: torch.nn.Module, samples: TensorDict) -> torch.Tensor:
    """Q(s_i, a_i) of every sample, without dropout (as the agent reads them)."""
    training = q_network.training
    q_network.eval()
    q = q_network(samples.select("image", "decision_map").clone())["action_value"]
    q_network.train(training)
    return q.gather(-1, samples["action"].unsqueeze(-1)).squeeze(-1)


def box_plot(history: torch.Tensor, algo: str, fixed_point: float, ylim: tuple[float, float], path: Path) -> np.ndarray:
    """One box per round (round 0: the shared initial Q-values), like the paper's figures; returns the RGB image."""
    fig, ax = plt.subplots(figsize=(10, 4))
    ax.boxplot(history.T.numpy(), positions=range(history.shape[0]), widths=0.6)
    ax.axhline(fixed_point, ls="--", color="grey", label=f"self-loop fixed point {fixed_point:.3f}")
    step = max(1, history.shape[0] // 10)
    ax.set_xticks(range(0, history.shape[0], step), [str(r) for r in range(0, history.shape[0], step)])
    ax.set(xlabel="update round", ylabel="assigned Q-value", ylim=ylim, title=f"{algo.upper()}: Q-value per update")
    ax.legend(loc="lower left")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    fig.canvas.draw()
    image = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
    plt.close(fig)
    return image


KEYS = {"seed": int, "samples": int, "reward": float, "rounds": int, "next_state": str, "algos": list[str],
        "learner": dict, "logger": dict, "run": dict}  # recipes/config/q_value_decay.yaml


def check(cfg: DictConfig) -> LearnerConfig:
    """Every value of the config, before the run directory is made; returns the learner's settings."""
    check_config(cfg, KEYS)
    for key in ("samples", "rounds"):
        if cfg[key] < 1:
            raise ValueError(f"{key} must be an int >= 1; got {cfg[key]!r}")
    if cfg.next_state not in NEXT_STATES:
        raise ValueError(f"next_state must be one of {', '.join(NEXT_STATES)}; got {cfg.next_state!r}")
    for algo in cfg.algos:
        check_algo(str(algo))
    check_logger(OmegaConf.to_container(cfg.logger))
    run = OmegaConf.to_container(cfg.run)
    unknown_keys("run", run, ("root", "dir"))
    check_value("run.root", run.get("root"), str)
    check_value("run.dir", run.get("dir"), str | None)
    return learner_config(cfg)


@hydra.main(config_path="config", config_name="q_value_decay", version_base="1.3")
def main(cfg: DictConfig) -> None:
    try:
        config = check(cfg)
        run = RunDirectory.create(cfg.run.root, "q_value_decay", cfg.seed, cfg.run.dir)
    except ValueError as err:
        end_process(exit_status(err))
    run.write_config(OmegaConf.to_yaml(cfg))
    torch.manual_seed(cfg.seed)  # network initialisation and dropout
    generator = torch.Generator().manual_seed(cfg.seed)  # samples and mini-batch order

    # Data and model: the same samples and the same initial network for every algorithm.
    samples = synthetic_samples(cfg.samples, cfg.reward, cfg.next_state, generator)
    initial_network = make_q_network("ddqn")
    logger = RunLogger(
        cfg.logger.backend,
        run.path,
        "q_value_decay",
        config=OmegaConf.to_container(cfg),
        project=cfg.logger.get("project", "canopy"),
        mode=cfg.logger.get("mode", "offline"),
    )

    # Loop: every round updates each sample once, then reads the Q-values assigned to the samples.
    histories: dict[str, torch.Tensor] = {}
    fixed_points: dict[str, float] = {}
    for algo in cfg.algos:
        q_network = copy.deepcopy(initial_network)
        learner = make_learner(algo, q_network, config=config)
        history = [assigned_q_values(q_network, samples)]
        for round_ in tqdm(range(1, cfg.rounds + 1), desc=f"{algo} update rounds", unit="round", dynamic_ncols=True):
            order = torch.randperm(cfg.samples, generator=generator)
            for batch_index in order.split(config.batch_size):
                learner.update(samples[batch_index].clone())
            history.append(assigned_q_values(q_network, samples))
            q1, median, q3 = torch.quantile(history[-1], torch.tensor([0.25, 0.5, 0.75])).tolist()
            logger.log_scalars({f"{algo}/q_q1": q1, f"{algo}/q_median": median, f"{algo}/q_q3": q3}, step=round_)
        histories[algo] = torch.stack(history)
        # A sample whose successor is itself settles where q = r + sign * gamma * q.
        fixed_points[algo] = cfg.reward / (1 - learner.loss.bootstrap_sign * config.gamma)
        medians = histories[algo].median(dim=1).values
        print(
            f"{algo}: median Q  round 0 {medians[0]:+.4f}  round {cfg.rounds // 2} {medians[cfg.rounds // 2]:+.4f}"
            f"  round {cfg.rounds} {medians[-1]:+.4f}  (self-loop fixed point {fixed_points[algo]:+.4f})"
        )

    # Report: raw values, a summary, one box plot per algorithm on a shared scale.
    with open(run.path / "q_values.csv", "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["algo", "round", "sample", "q_value"])
        for algo, history in histories.items():
            for round_, values in enumerate(history.tolist()):
                writer.writerows([algo, round_, i, v] for i, v in enumerate(values))
    summary = {
        algo: {
            "median_per_round": history.median(dim=1).values.tolist(),
            "iqr_last_round": (torch.quantile(history[-1], 0.75) - torch.quantile(history[-1], 0.25)).item(),
            "self_loop_fixed_point": fixed_points[algo],
        }
        for algo, history in histories.items()
    }
    run.summary_json.write_text(json.dumps(summary, indent=2))
    # One scale for all plots, wide enough for the fixed-point lines too.
    low = min([h.min().item() for h in histories.values()] + list(fixed_points.values()))
    high = max([h.max().item() for h in histories.values()] + list(fixed_points.values()))
    pad = 0.05 * (high - low)
    for algo, history in histories.items():
        path = run.path / f"q_value_decay_{algo}.png"
        image = box_plot(history, algo, fixed_points[algo], (low - pad, high + pad), path)
        logger.log_image(f"{algo}/q_value_decay", image, step=cfg.rounds)
    logger.finish()
    run.release()
    print(f"run directory: {run.path}")


if __name__ == "__main__":
    try:
        check_command_line(CONFIG_DIR, "q_value_decay")  # hydra's own refusals as one line, exit 2
    except ValueError as err:
        end_process(exit_status(err))
    main()
