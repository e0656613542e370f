"""The Q-value decay experiment (Section "Extended Double Deep Q-Network", the DDQN* and EDDQN box plots).

100 synthetic state-action samples, all with the free-cell reward −0.04 and a non-terminal next state, start
from the same network (so the same initial Q-values) for DDQN* and for EDDQN and are updated round after round
with the paper's hyper-parameters; the box plots show the Q-value assigned to the 100 samples per round. The
dashed line is the self-loop fixed point of each target rule: r / (1 − γ) for DDQN*, r / (1 + γ) for EDDQN.

    python recipes/q_value_decay.py [rounds=40] [next_state=same] [logger=wandb]
    python recipes/q_value_decay.py runs=runs/paper_tables-standard   # the trained models of the protocol

With `runs` (a protocol root, recipes/paper_tables.py), each algorithm starts from its trained model
`<runs>/<algo>-<seed>` instead: its network, its learner's settings and 100 states of its own replay, every
reward set to the free-cell one and no episode ending, so the boxes show where each target rule drives the
Q-values a trained agent holds.

Writes config.yaml, q_values.csv, summary.json and one PNG per algorithm into the run directory.
"""

from __future__ import annotations

import copy
import csv
import json
import sys
import warnings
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

from modules import NetworkConfig, make_learner, make_q_network  # noqa: E402
from pipeline.cli.command_line import end_process, exit_status, run_recipe  # noqa: E402
from pipeline.cli.schemas import NEXT_STATES, QValueDecaySettings  # noqa: E402
from pipeline.training.agent import load_agent  # noqa: E402
from pipeline.training.config_schema import typed  # noqa: E402
from pipeline.training.loggers import RunLogger  # noqa: E402
from pipeline.training.run_dir import RunDirectory  # noqa: E402

CONFIG_DIR = Path(__file__).resolve().parent / "config"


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
    q = q_network(samples.select(*q_network.in_keys).clone())["action_value"]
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


def trained_start(runs: Path, algo: str, seed: int, n: int, reward: float):
    """(network, learner, its settings, samples) of the trained `<runs>/<algo>-<seed>`: n replayed states, each
    rewarded `reward`, none ending an episode."""
    run_dir = Path(runs) / f"{algo}-{seed}"
    if not (run_dir / "summary.json").is_file():
        raise ValueError(f"runs={str(runs)!r} has no finished training run {algo}-{seed} "
                         f"(no {run_dir / 'summary.json'})")
    _, agent = load_agent(run_dir)
    if agent.sequence_length is not None:
        raise ValueError(f"algos: {algo} is recurrent; the Q-value decay samples single transitions (ddqn, eddqn, dqn)")
    if len(agent.replay) < n:
        raise ValueError(f"samples={n} is more than the {len(agent.replay)} transitions replayed by {run_dir}")
    with warnings.catch_warnings():  # the replay's "conflicting batch_sizes" warning: the larger sample is meant
        warnings.simplefilter("ignore", UserWarning)
        samples = agent.replay.sample(batch_size=n).clone()
    samples["next", "reward"] = torch.full_like(samples["next", "reward"], reward)
    for key in ("done", "terminated", "truncated"):
        if ("next", key) in samples.keys(True):
            samples["next", key] = torch.zeros_like(samples["next", key])
    return agent.q_net, agent.learner, agent.learner_cfg, samples


def check(cfg: DictConfig) -> QValueDecaySettings:
    """Every value of the config, typed, before the run directory is made."""
    settings = typed(QValueDecaySettings, cfg)
    if settings.runs is not None and not Path(settings.runs).is_dir():
        raise ValueError(f"runs={settings.runs!r} is not a directory (a protocol root of recipes/paper_tables.py)")
    return settings


@hydra.main(config_path="config", config_name="q_value_decay", version_base="1.3")
def main(cfg: DictConfig) -> None:
    try:
        settings = check(cfg)
        config = settings.learner
        run = RunDirectory.create(settings.run.root, "q_value_decay", settings.seed, settings.run.dir)
    except ValueError as err:
        end_process(exit_status(err))
    run.write_config(OmegaConf.to_yaml(OmegaConf.structured(settings)))
    torch.manual_seed(settings.seed)  # network initialisation and dropout
    generator = torch.Generator().manual_seed(settings.seed)  # samples and mini-batch order

    # Data and model: the same samples and the same initial network for every algorithm.
    samples = synthetic_samples(settings.samples, settings.reward, settings.next_state, generator)
    initial_network = make_q_network("ddqn", network=NetworkConfig.paper())  # the paper's table, as its figure
    log = settings.logger
    logger = RunLogger(log.backend, run.path, "q_value_decay",
                       config=OmegaConf.to_container(OmegaConf.structured(settings)), project=log.project,
                       mode=log.mode)

    # Loop: every round updates each sample once, then reads the Q-values assigned to the samples.
    histories: dict[str, torch.Tensor] = {}
    fixed_points: dict[str, float] = {}
    rng_state, order_state = torch.get_rng_state(), generator.get_state()
    for algo in settings.algos:
        # Every algorithm draws the same random numbers (replayed states, dropout, mini-batch order), so that its
        # panel does not depend on which algorithms ran before it.
        torch.set_rng_state(rng_state)
        generator.set_state(order_state)
        lcfg = config
        if settings.runs is None:
            q_network = copy.deepcopy(initial_network)
            learner = make_learner(algo, q_network, config=config)
        else:
            try:
                q_network, learner, lcfg, samples = trained_start(Path(settings.runs), algo, settings.seed,
                                                                  settings.samples, settings.reward)
            except ValueError as err:
                end_process(exit_status(err))
        history = [assigned_q_values(q_network, samples)]
        for round_ in tqdm(range(1, settings.rounds + 1), desc=f"{algo} update rounds", unit="round",
                           dynamic_ncols=True):
            order = torch.randperm(settings.samples, generator=generator)
            for batch_index in order.split(lcfg.batch_size):
                learner.update(samples[batch_index].clone())
            history.append(assigned_q_values(q_network, samples))
            q1, median, q3 = torch.quantile(history[-1], torch.tensor([0.25, 0.5, 0.75])).tolist()
            logger.log_scalars({f"{algo}/q_q1": q1, f"{algo}/q_median": median, f"{algo}/q_q3": q3}, step=round_)
        histories[algo] = torch.stack(history)
        # A sample whose successor is itself settles where q = r + sign * gamma * q.
        fixed_points[algo] = settings.reward / (1 - learner.loss.bootstrap_sign * lcfg.gamma)
        medians = histories[algo].median(dim=1).values
        print(
            f"{algo}: median Q  round 0 {medians[0]:+.4f}  "
            f"round {settings.rounds // 2} {medians[settings.rounds // 2]:+.4f}"
            f"  round {settings.rounds} {medians[-1]:+.4f}  (self-loop fixed point {fixed_points[algo]:+.4f})"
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
        logger.log_image(f"{algo}/q_value_decay", image, step=settings.rounds)
    logger.finish()
    run.release()
    print(f"run directory: {run.path}")


if __name__ == "__main__":
    run_recipe(main, CONFIG_DIR, "q_value_decay")
