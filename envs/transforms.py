"""The paper's image pipeline as TorchRL transforms ("Perception"): grey-scale, 84 × 84, normalised to [-1, 1]."""

from __future__ import annotations

from collections.abc import Sequence

import torch
import torch.nn.functional as F
from tensordict import TensorDictBase
from torchrl.data import Bounded, Composite
from torchrl.envs.transforms import Compose, GrayScale, ObservationNorm, Resize, ToTensorImage, Transform


class ResizeImage(Resize):
    """TorchRL's `Resize` without torchvision: bilinear with antialiasing through `torch.nn.functional`.

    TorchRL's own `Resize` calls torchvision, and no torchvision wheel imports beside the CPU torch our machines
    use, so only the resampling is replaced; the spec handling is TorchRL's.
    """

    def __init__(self, w: int, h: int | None = None, in_keys: Sequence[str] | None = None,
                 out_keys: Sequence[str] | None = None) -> None:
        in_keys = list(in_keys or ["pixels"])
        super(Resize, self).__init__(in_keys=in_keys, out_keys=list(out_keys or in_keys))
        self.w, self.h = int(w), int(h if h is not None else w)
        self.interpolation = "bilinear"

    def _apply_transform(self, observation: torch.Tensor) -> torch.Tensor:
        if observation.shape[-2:] == torch.Size([self.w, self.h]):
            return observation
        lead = observation.shape[:-3]
        flat = observation.reshape(-1, *observation.shape[-3:])
        out = F.interpolate(flat, size=(self.w, self.h), mode="bilinear", align_corners=False, antialias=True)
        return out.reshape(*lead, *out.shape[-3:])


def default_transforms(in_key: str = "pixels", out_key: str = "image", size: int = 84) -> Compose:
    """RGB uint8 (H, W, 3) at `in_key` -> grey float (1, size, size) in [-1, 1] at `out_key`.

    Each stage is a plain TorchRL transform, so research code can drop one or put another (weather) in front.
    """
    return Compose(
        ToTensorImage(in_keys=[in_key], out_keys=[out_key]),  # uint8 HWC -> float CHW in [0, 1]
        GrayScale(in_keys=[out_key]),
        ResizeImage(size, size, in_keys=[out_key]),
        ObservationNorm(loc=-1.0, scale=2.0, in_keys=[out_key], standard_normal=False),  # x * 2 - 1
    )


class BlankImage(Transform):
    """Grid-only mode (`env.render=false`): the frame `default_transforms` makes of the constant black frame, all
    -1, written once per step instead of being computed from the blank pixels each time.

    Same key, shape and values as the full pipeline gives, at a fraction of its cost (the pipeline's four stages
    were ~40 % of a grid-only env step); the pixels and depth the env emits are left as they are.
    """

    def __init__(self, out_key: str = "image", size: int = 84) -> None:
        super().__init__(in_keys=[], out_keys=[out_key])
        self.register_buffer("frame", torch.full((1, size, size), -1.0))

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        return next_tensordict.set(self.out_keys[0], self.frame.clone())

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        return self._call(tensordict_reset)

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        observation_spec[self.out_keys[0]] = Bounded(-1.0, 1.0, shape=self.frame.shape, dtype=torch.float32,
                                                     device=observation_spec.device)
        return observation_spec
