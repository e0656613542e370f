"""canopy's learning core: dual-branch Q-network, DRQN*, the policy and the EDDQN / DDQN* / DQN* losses."""

import importlib
import importlib.util

_EXPORTS = {
    **dict.fromkeys(["ActionControl", "action_counts"], "modules.action_control"),
    **dict.fromkeys(["ALGORITHMS", "ALGOS", "Algorithm", "check_algo", "make_loss", "make_q_network", "recurrent_algo"],
                    "modules.algorithms"),
    "DRQNet": "modules.drqn",
    "ValidEGreedyModule": "modules.exploration",
    **dict.fromkeys(["Learner", "make_learner"], "modules.learner"),
    **dict.fromkeys(["LearnerConfig", "MAP_BRANCHES", "NetworkConfig"], "modules.configs"),
    **dict.fromkeys(["DDQNStarLoss", "DQNStarLoss", "EDDQNLoss"], "modules.losses"),
    "make_policy": "modules.policy",
    **dict.fromkeys(["DualBranchEncoder", "DualBranchQNet", "DualBranchTorchNet"], "modules.q_network"),
    "QTargetEstimator": "modules.q_targets",
}
"""Where each name of the package lives: imported on first use (PEP 562), so that the configs (modules.configs) are
read without loading torch: a bad value on the command line is refused before torch loads."""


def __getattr__(name: str):
    if name in _EXPORTS:
        value = getattr(importlib.import_module(_EXPORTS[name]), name)
    elif importlib.util.find_spec(f"modules.{name}") is not None:  # a submodule, as after the eager imports of old
        value = importlib.import_module(f"modules.{name}")
    else:
        raise AttributeError(f"module 'modules' has no attribute {name!r}")
    globals()[name] = value
    return value


__all__ = [
    "ALGORITHMS",
    "ALGOS",
    "Algorithm",
    "ActionControl",
    "DDQNStarLoss",
    "DQNStarLoss",
    "DRQNet",
    "DualBranchEncoder",
    "DualBranchQNet",
    "DualBranchTorchNet",
    "EDDQNLoss",
    "LearnerConfig",
    "MAP_BRANCHES",
    "NetworkConfig",
    "Learner",
    "QTargetEstimator",
    "ValidEGreedyModule",
    "action_counts",
    "check_algo",
    "make_learner",
    "make_loss",
    "make_policy",
    "make_q_network",
    "recurrent_algo",
]
