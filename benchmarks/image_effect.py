"""Does a trained model read its camera? Branch I's dead units and the effect of another frame on the decision.

Flies the model's greedy policy (ε = 0, valid moves) in computer-vision mode for `--states` steps (the states it
acts on), then replaces each state's frame and reports how far the Q-values and the greedy move change:

- ``foreign``: another state's frame of the same set; ``blank``: a mid-grey frame; ``noise``: uniform in [-1, 1];
- each weather of `--weather`: the *same* scene in that weather (the same seed and moves in an env with the
  weather transform, so only the frame differs);
- in a world with moving bodies (the savanna's animals): the same scene drawn without them (the same moves, the
  animals still blocking cells, only the picture differs), over every state and over the states whose frame shows
  an animal.

    python benchmarks/image_effect.py runs/<run>                 # 200 states of the training forest
    python benchmarks/image_effect.py runs/<run> --world-seed 1000 --weather fog15,fog30,snow30
    python benchmarks/image_effect.py runs/<run> --weather fog15,fog30,fog50,fog70   # an intensity sweep
    python benchmarks/image_effect.py runs/<run> --domain savanna --weather ''   # the moving animals
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import torch
from tensordict import TensorDict

from modules import make_policy
from modules.image_effect import image_effect
from pipeline.training.agent import load_agent

STATE_KEYS = ("image", "decision_map", "visits", "action_mask", "is_init", "recurrent_state_h", "recurrent_state_c")


def greedy_states(factory, q_net, states: int, seed: int) -> tuple[TensorDict, list[int]]:
    """`states` observations the greedy policy acts on, and the moves it took (to replay them in other weather)."""
    env = factory()
    env.set_seed(seed)
    policy = make_policy(q_net, epsilon=0.0, greedy_masked=True)
    td, seen, moves = env.reset(), [], []
    with torch.no_grad():
        while len(seen) < states:
            td = policy(td)
            # DRQN*: with the hidden state it acted from, so that each state is read as the policy read it.
            seen.append(td.select(*[k for k in STATE_KEYS if k in td.keys()]).clone())
            moves.append(int(td["action"]))
            td = env.step(td)
            done = bool(td["next", "done"])
            td = env.reset() if done else td["next"]
    env.close()
    return torch.stack(seen), moves


def replayed_images(factory, moves: list[int], seed: int, hide_movers: bool = False) -> torch.Tensor | None:
    """The frames of the same moves from the same seed through `factory` (another weather, the same scenes);
    `hide_movers`: drawn without the moving bodies, which still block cells (only the camera's world loses them),
    or None in a world without any."""
    env = factory()
    if hide_movers:
        sim = env.base_env.core.sim
        if not sim.world.movers:
            env.close()
            return None
        sim.world = replace(sim.world, movers=())
    env.set_seed(seed)
    td, frames = env.reset(), []
    for move in moves:
        frames.append(td["image"].clone())
        td["action"] = torch.tensor(move)
        td = env.step(td)
        td = env.reset() if bool(td["next", "done"]) else td["next"]
    env.close()
    return torch.stack(frames)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", help="a training run directory (or a mission directory)")
    parser.add_argument("--states", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--world-seed", type=int, default=None, help="the world (default: the training world)")
    parser.add_argument("--domain", default=None, help="forest | plain | savanna (default: the training domain)")
    parser.add_argument("--weather", default="fog15,fog30",
                        help="comma-separated weather names, the paper's (fog15) or any percentage (fog50); ''"
                             " for none")
    args = parser.parse_args()
    torch.set_num_threads(1)
    _, agent = load_agent(args.run)
    factory = agent.env_factory.with_env(mode="computer_vision")
    if args.world_seed is not None:
        factory = factory.with_env(seed=args.world_seed)
    if args.domain is not None:
        factory = factory.with_env(domain=args.domain)
    q_net = agent.q_net.eval()
    states, moves = greedy_states(factory, q_net, args.states, args.seed)
    g = torch.Generator().manual_seed(args.seed)
    rows = {"foreign": image_effect(q_net, states, "foreign"), "blank": image_effect(q_net, states, "blank"),
            "noise": image_effect(q_net, states, images=torch.rand(states["image"].shape, generator=g) * 2 - 1)}
    for name in filter(None, args.weather.split(",")):
        rows[name] = image_effect(q_net, states, images=replayed_images(factory.with_env(weather=name), moves,
                                                                        args.seed))
    shown, unseen = None, replayed_images(factory, moves, args.seed, hide_movers=True)
    if unseen is not None:
        # The share of each frame's pixels the animals change (by more than ~2 grey levels of 255).
        covered = ((states["image"].float() - unseen.float()).abs().flatten(1) > 4 / 255).float().mean(1)
        shown = covered > 0
        rows["no animals"] = image_effect(q_net, states, images=unseen)
        for name, subset in (("no animals, in view", shown), ("no animals, >= 5 %", covered >= 0.05)):
            if subset.any():
                rows[name] = image_effect(q_net, states[subset], images=unseen[subset])
    first = next(iter(rows.values()))
    if first is None:
        print(f"{args.run}: the network has no image branch")
        return
    print(f"{args.run}: {first.states} greedy states, branch I dead units {first.dead_units} of 10, "
          f"zero outputs {first.zero_share:.1%}, Q spread over valid moves {first.q_spread:.4f}")
    if shown is not None:
        print(f"moving bodies in view in {int(shown.sum())} of {len(shown)} frames (median "
              f"{covered[shown].median():.1%} of the pixels; >= 5 % in {int((covered >= 0.05).sum())})")
    print(f"{'frame replaced by':<22} {'mean |dQ|':>10} {'dQ / spread':>12} {'greedy move changed':>20}")
    for name, e in rows.items():
        print(f"{name:<22} {e.mean_abs_dq:>10.4f} {e.dq_over_spread:>12.3f} {e.action_changed:>20.1%}")


if __name__ == "__main__":
    main()
