"""The dual-branch action-value network of Section "Network Structure" (Table network_structure).

Two inputs, as the paper's "double state input": the grey-scale frame ``s_t`` (branch I) and the
decision map ``m̂_t`` (branch M); the branches are concatenated (110 features) and a dense layer gives the
four Q-values (forward, backward, left, right).

Strides and padding are not in the paper. The authors' code is Keras, so Keras' defaults are used:
``Conv2D`` with stride 1 and ``'valid'`` padding, ``MaxPooling2D`` with stride equal to the pool size
(2). On an 84×84 frame this gives 84 → 77 → 38 → 35 → 17 → 15 → 7, i.e. 7·7·64 = 3136 features before
the first dense layer. Keras' ``PReLU`` learns one slope per unit by default, so the map branch's PReLU
has 100 parameters. Weight initialisation is left at PyTorch's defaults (the paper does not state one).
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict.nn import TensorDictModule
from torch import nn

NUM_ACTIONS = 4
"""forward, backward, left, right (Section "Network Structure", last paragraph)."""

IMAGE_FEATURES = 10
"""Output of branch I: "a feature map of size 10" (cluttered / non-cluttered features)."""

MAP_FEATURES = 100
"""Output of branch M: the decision map keeps its size, 10×10 = 100."""

CONCAT_FEATURES = IMAGE_FEATURES + MAP_FEATURES
"""Concatenated[I, M], 110 in both tables."""

DEFAULT_IN_KEYS = ("image", "decision_map")
"""The keys envs.default_transforms() writes (docs/architecture.md)."""


class ImageBranch(nn.Sequential):
    """Branch I of Table network_structure: three conv + max-pool stages, flatten, dense 256, dense 10.

    Dropout 0.5 follows the first dense layer ("A dropout of 0.5 follows the first dense layer of size
    256"). Expects ``(N, 1, H, W)``.
    """

    def __init__(self, image_size: int = 84, dropout: float = 0.5) -> None:
        convs = nn.Sequential(
            nn.Conv2d(1, 32, kernel_size=8),
            nn.ReLU(),
            nn.MaxPool2d(2),
            nn.Conv2d(32, 64, kernel_size=4),
            nn.ReLU(),
            nn.MaxPool2d(2),
            nn.Conv2d(64, 64, kernel_size=3),
            nn.ReLU(),
            nn.MaxPool2d(2),
            nn.Flatten(),
        )
        # Sized by a dry run rather than by hand so that another image_size also works.
        with torch.no_grad():
            flat = convs(torch.zeros(1, 1, image_size, image_size)).shape[-1]
        super().__init__(
            *convs,
            nn.Linear(flat, 256),
            nn.ReLU(),
            nn.Dropout(dropout),
            nn.Linear(256, IMAGE_FEATURES),
            nn.ReLU(),
        )


class MapBranch(nn.Sequential):
    """Branch M of Table network_structure: the 100 decision-map values → dense 100 → PReLU.

    Expects ``(N, 100)``; ``nn.PReLU(100)`` reads dimension 1 as the unit axis, which is why the
    encoder flattens every leading dimension first.
    """

    def __init__(self, map_cells: int = MAP_FEATURES) -> None:
        super().__init__(nn.Linear(map_cells, MAP_FEATURES), nn.PReLU(MAP_FEATURES))


class DualBranchEncoder(nn.Module):
    """Branches I and M and their concatenation: ``(…, 1, H, W), (…, 10, 10) → (…, 110)``.

    Any number of leading dimensions is accepted (one step, a batch, or a ``[batch, time]`` slice for
    DRQN*), which is what Keras' ``TimeDistributed`` wrapper does in Table drqn_structure.
    """

    def __init__(self, image_size: int = 84, dropout: float = 0.5) -> None:
        super().__init__()
        self.image_branch = ImageBranch(image_size, dropout)
        self.map_branch = MapBranch()

    def forward(self, image: torch.Tensor, decision_map: torch.Tensor) -> torch.Tensor:
        lead = image.shape[:-3]
        image_features = self.image_branch(image.reshape(-1, *image.shape[-3:]))
        map_features = self.map_branch(decision_map.reshape(image_features.shape[0], -1))
        return torch.cat([image_features, map_features], dim=-1).reshape(*lead, CONCAT_FEATURES)


class DualBranchNet(nn.Module):
    """The whole of Table network_structure: encoder, then a dense layer to the 4 Q-values (no activation)."""

    def __init__(self, image_size: int = 84, dropout: float = 0.5, num_actions: int = NUM_ACTIONS) -> None:
        super().__init__()
        self.encoder = DualBranchEncoder(image_size, dropout)
        self.head = nn.Linear(CONCAT_FEATURES, num_actions)

    def forward(self, image: torch.Tensor, decision_map: torch.Tensor) -> torch.Tensor:
        return self.head(self.encoder(image, decision_map))


class DualBranchQNet(TensorDictModule):
    """DQN* / DDQN* / EDDQN action-value network (Table network_structure) as a TensorDictModule.

    Reads ``in_keys`` (image, decision map) and writes ``out_key`` (``"action_value"``, shape ``(…, 4)``),
    so that TorchRL's ``QValueActor`` / ``QValueModule`` can pick the action, with or without the
    ``action_mask`` (see :func:`modules.policy.make_policy`).
    """

    def __init__(
        self,
        in_keys: Sequence[str] = DEFAULT_IN_KEYS,
        out_key: str = "action_value",
        *,
        image_size: int = 84,
        dropout: float = 0.5,
        num_actions: int = NUM_ACTIONS,
    ) -> None:
        super().__init__(DualBranchNet(image_size, dropout, num_actions), in_keys=list(in_keys), out_keys=[out_key])
