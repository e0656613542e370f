"""canopy's learning core: dual-branch Q-network, DRQN*, the policy and the EDDQN / DDQN* / DQN* losses."""

from modules.action_control import ActionControl, action_counts
from modules.algorithms import ALGORITHMS, ALGOS, Algorithm, check_algo, make_loss, make_q_network, recurrent_algo
from modules.drqn import DRQNet
from modules.exploration import ValidEGreedyModule
from modules.learner import Learner, LearnerConfig, make_learner
from modules.losses import DDQNStarLoss, DQNStarLoss, EDDQNLoss
from modules.policy import make_policy
from modules.q_network import MAP_BRANCHES, DualBranchEncoder, DualBranchQNet, DualBranchTorchNet, NetworkConfig
from modules.q_targets import QTargetEstimator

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
