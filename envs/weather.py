"""Weather as a TorchRL transform: snow, dust and fog at the paper's intensities ("Robustness to Varying Weather").

The paper tests light (15 %, "85 % max visibility") and heavy (30 %, "70 % max visibility") snow, dust and fog
(Table "visibility"). Here intensity `i` maps to a meteorological visibility V through the env's view distance
D, the farthest anything is visible in a clear frame (the far plane):

    V = (1 - i) * D * HAZE[kind],        β = 3.912 / V (Koschmieder),        t = exp(-β d),
    I = J t + A (1 - t)                   (atmospheric scattering on the depth buffer d, metres)

so fog15 leaves a visual range (2 % contrast) of 85 % of D and fog30 of 70 %. Snow and dust scatter less
(HAZE 3 and 2: their airlight is whiter and warmer) and add particle fields instead, seeded and moving
coherently from frame to frame: snowflakes fall with a light wind, dust motes drift sideways on a stronger one.
Dust also tints the frame and cuts its contrast to (1 - i). Particles live at depths in front of the camera,
so a tree trunk nearer than a flake hides it, and their size and speed on screen fall with depth.

The transform reads `pixels` (uint8 HWC) and `depth` and writes `pixels`; place it before
`envs.default_transforms()` so the network's grey-scale image sees the weather. Nothing that obstacle
detection or rewards read (decision_map, action_mask, ...) is touched, nor `depth` itself.

    TransformedEnv(env, Compose(envs.Weather("fog", 0.30), envs.default_transforms()))
    TransformedEnv(env, Compose(envs.weather_from_name("snow15"), envs.default_transforms()))
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from numbers import Real

import numpy as np
import torch
from tensordict import TensorDictBase
from torchrl.data import Composite
from torchrl.envs.transforms import Transform

from envs.checks import check_number

KOSCHMIEDER = 3.912  # -ln(0.02): the visual range is where an object's contrast falls to 2 %
WEATHER_KINDS = ("snow", "dust", "fog", "none")
PRESETS = {"snow15": ("snow", 0.15), "snow30": ("snow", 0.30), "dust15": ("dust", 0.15),
           "dust30": ("dust", 0.30), "fog15": ("fog", 0.15), "fog30": ("fog", 0.30), "none": ("none", 0.0)}
WEATHER_NAMES = tuple(PRESETS)
MIN_VISIBILITY = 0.05  # m; intensity 1 would mean V = 0 (an opaque wall of airlight)
TAPER = float(np.exp(-2.0))  # the kernel's value at 2σ
STENCILS = np.array([1, 2, 4, 8, 16])  # px: half-widths of the particle stencils (larger particles are clipped)


@dataclass(frozen=True)
class Particles:
    """A particle field; speeds are metres per frame in the camera plane (x right, y up)."""

    per_frame: float  # particles in the field at intensity 1
    radius: float  # m (stylised: real flakes would be sub-pixel at 84 × 84)
    opacity: float
    colour: tuple[int, int, int]
    fall: tuple[float, float]  # range of the downward speed
    wind: float  # std of the shared sideways speed (drawn per reset)
    wind_floor: float  # least |sideways speed| (dust always drifts)
    sway: float  # amplitude of each particle's own wobble (m)
    depth: tuple[float, float] = (0.4, 10.0)  # m in front of the camera


@dataclass(frozen=True)
class Kind:
    haze: float  # V multiplier (fog 1: the visibility law alone)
    airlight: tuple[int, int, int]
    particles: Particles | None = None
    tint: tuple[int, int, int] | None = None  # dust: a warm cast and a contrast cut


KINDS = {
    "fog": Kind(haze=1.0, airlight=(214, 218, 222)),
    "snow": Kind(haze=3.0, airlight=(232, 235, 240),
                 particles=Particles(per_frame=2500, radius=0.03, opacity=0.9, colour=(250, 250, 252),
                                     fall=(0.05, 0.10), wind=0.03, wind_floor=0.0, sway=0.02)),
    "dust": Kind(haze=2.0, airlight=(198, 164, 118), tint=(200, 160, 110),
                 particles=Particles(per_frame=3000, radius=0.014, opacity=0.75, colour=(104, 80, 54),
                                     fall=(-0.01, 0.01), wind=0.04, wind_floor=0.12, sway=0.015)),
}


def visibility(kind: str, intensity: float, view_distance: float) -> float:
    """Meteorological visibility V (m) of `kind` at `intensity` in an env whose far plane is `view_distance`."""
    return max((1.0 - intensity) * view_distance * KINDS[kind].haze, MIN_VISIBILITY)


def scatter(rgb: torch.Tensor, depth: torch.Tensor, visibility_m: float, airlight) -> torch.Tensor:
    """Atmospheric scattering: I = J t + A (1 - t), t = exp(-β d), β = 3.912 / V. `rgb` float (..., H, W, 3)."""
    t = torch.exp(-(KOSCHMIEDER / visibility_m) * depth.to(rgb.dtype)).unsqueeze(-1)
    return rgb * t + torch.as_tensor(airlight, dtype=rgb.dtype, device=rgb.device) * (1 - t)


def _check(kind, intensity) -> None:
    if not isinstance(kind, str) or kind not in WEATHER_KINDS:
        raise ValueError(f"weather kind must be one of {', '.join(WEATHER_KINDS)}; got {kind!r}")
    check_number("weather intensity", intensity, 0, 1)


class Weather(Transform):
    """Snow, dust or fog on the camera frame, before grey-scale (see the module docstring for the model).

    Args:
        kind: "snow", "dust", "fog" or "none" (the identity).
        intensity: in [0, 1]; the paper's light is 0.15 and heavy 0.30.
        seed: seeds the particle generator (a `numpy.random.Generator`; no global RNG). Every env reset draws
            a fresh particle field from it, so one seed gives one sequence of fields.
        view_distance: D in metres; by default the upper bound of the parent env's `depth` spec (its far plane).
        in_keys / out_keys: the RGB frame (uint8, (..., H, W, 3)); `depth_key`: its metric depth (..., H, W).

    Batched tensordicts keep one particle field per batch element; a partial reset (`"_reset"`) redraws only
    the fields of the elements being reset.
    """

    def __init__(self, kind: str, intensity: float = 0.15, *, seed: int = 0, view_distance: float | None = None,
                 in_keys=("pixels",), out_keys=None, depth_key: str = "depth") -> None:
        _check(kind, intensity)
        if view_distance is not None and (not isinstance(view_distance, Real) or not view_distance > 0):
            raise ValueError(f"view_distance must be a positive number of metres; got {view_distance!r}")
        in_keys = list(in_keys)
        super().__init__(in_keys=in_keys, out_keys=list(out_keys) if out_keys is not None else in_keys)
        self.kind, self.intensity, self.depth_key = kind, float(intensity), depth_key
        self._view_distance = None if view_distance is None else float(view_distance)
        self.set_seed(seed)

    def __repr__(self) -> str:
        return f"{type(self).__name__}(kind={self.kind!r}, intensity={self.intensity})"

    def set_seed(self, seed: int) -> None:
        """Restart the particle generator from `seed`; the next frame draws a new field."""
        self.seed = int(seed)
        self._rng = np.random.default_rng([self.seed, 0x3EA7])
        self._state: dict[str, np.ndarray] | None = None

    # --- where D comes from -----------------------------------------------------------------------------------
    @property
    def view_distance(self) -> float:
        if self._view_distance is None:
            parent = self.parent
            spec = parent.observation_spec.get(self.depth_key, None) if parent is not None else None
            if spec is None:
                raise ValueError(f"Weather needs the view distance: pass view_distance= or use it in a "
                                 f"TransformedEnv whose observation spec has {self.depth_key!r}")
            self._view_distance = float(spec.space.high.max())
        return self._view_distance

    # --- TorchRL hooks ----------------------------------------------------------------------------------------
    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        if self.kind == "none":
            return tensordict_reset
        frame = tensordict_reset.get(self.in_keys[0], None)
        if frame is not None and KINDS[self.kind].particles is not None:
            batch = int(np.prod(frame.shape[:-3], dtype=np.int64))
            mask = tensordict.get("_reset", None) if tensordict is not None else None
            rows = None if mask is None else mask.reshape(batch, -1).any(-1).cpu().numpy()
            self._respawn(batch, rows)
        return self._call(tensordict_reset, advance=False)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        return self._call(tensordict)

    def _call(self, next_tensordict: TensorDictBase, advance: bool = True) -> TensorDictBase:
        if self.kind == "none":
            return next_tensordict
        depth = next_tensordict.get(self.depth_key, None)
        for in_key, out_key in zip(self.in_keys, self.out_keys):
            frame = next_tensordict.get(in_key, None)
            if frame is None:
                if self.missing_tolerance:
                    continue
                raise KeyError(f"{self}: {in_key!r} not found in the tensordict")
            if depth is None or depth.shape != frame.shape[:-1]:
                raise ValueError(f"{self} needs {self.depth_key!r} of shape {tuple(frame.shape[:-1])} (metres) "
                                 f"beside {in_key!r}; got {None if depth is None else tuple(depth.shape)}. "
                                 f"Place it before resizing transforms")
            next_tensordict.set(out_key, self.apply(frame, depth, advance=advance))
        return next_tensordict

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        for in_key, out_key in zip(self.in_keys, self.out_keys):
            if out_key != in_key and in_key in observation_spec.keys(True):
                observation_spec[out_key] = observation_spec[in_key].clone()
        return observation_spec

    # --- the picture ------------------------------------------------------------------------------------------
    def apply(self, frame: torch.Tensor, depth: torch.Tensor, advance: bool = True) -> torch.Tensor:
        """Weather on uint8 frames (..., H, W, 3) with depth (..., H, W); `advance` moves particles one frame."""
        if self.kind == "none":
            return frame
        spec, i = KINDS[self.kind], self.intensity
        rgb = frame.to(torch.float32)
        if spec.tint is not None:
            # Dust: a warm cast and a contrast cut to (1 - i), about each frame's mean.
            tint = torch.as_tensor(spec.tint, dtype=rgb.dtype, device=rgb.device)
            rgb = rgb * (1 - 0.6 * i) + rgb * (tint / tint.mean()) * (0.6 * i)
            mean = rgb.mean(dim=(-3, -2), keepdim=True)
            rgb = mean + (rgb - mean) * (1 - i)
        rgb = scatter(rgb, depth, visibility(self.kind, i, self.view_distance), spec.airlight)
        if spec.particles is not None and i > 0:
            lead, (h, w) = frame.shape[:-3], frame.shape[-3:-1]
            batch = int(np.prod(lead, dtype=np.int64))
            if self._state is None or self._state["u"].shape[0] != batch:
                self._respawn(batch, None)
            if advance:
                self._advance(w / h)
            alpha = self._splat(h, w, depth.reshape(batch, h, w)).reshape(*lead, h, w, 1)
            colour = torch.as_tensor(spec.particles.colour, dtype=rgb.dtype, device=rgb.device)
            rgb = rgb * (1 - alpha) + colour * alpha
        return rgb.round_().clamp_(0, 255).to(torch.uint8)

    # --- particles --------------------------------------------------------------------------------------------
    @property
    def particles(self) -> dict[str, np.ndarray] | None:
        """The particle state: `u`, `v` (fractions of the frame's width and height, v down), `z` (m), ..."""
        return self._state

    def _draw(self, rows: int) -> dict[str, np.ndarray]:
        p, rng = KINDS[self.kind].particles, self._rng
        n = int(round(p.per_frame * self.intensity))
        z0, z1 = p.depth
        wind = rng.normal(0.0, p.wind, (rows, 1))
        wind = np.where(np.abs(wind) < p.wind_floor, np.sign(wind + 1e-12) * p.wind_floor, wind)
        return {
            "u": rng.random((rows, n)), "v": rng.random((rows, n)),
            "z": np.sqrt(z0 * z0 + (z1 * z1 - z0 * z0) * rng.random((rows, n))),  # p(z) ∝ z
            "fall": rng.uniform(*p.fall, (rows, n)), "wind": wind * rng.uniform(0.9, 1.1, (rows, n)),
            "phase": rng.uniform(0, 2 * np.pi, (rows, n)), "frame": np.zeros((rows, 1)),
        }

    def _respawn(self, batch: int, rows: np.ndarray | None) -> None:
        if self._state is None or self._state["u"].shape[0] != batch or rows is None:
            self._state = self._draw(batch)
            return
        fresh = self._draw(int(rows.sum()))
        for key, value in fresh.items():
            self._state[key][rows] = value

    def _advance(self, aspect: float) -> None:
        """One frame: every particle moves by its velocity (shared wind, own fall, a slow sway) over its depth."""
        s, p = self._state, KINDS[self.kind].particles
        s["frame"] = s["frame"] + 1
        sway = p.sway * np.cos(0.5 * s["frame"] + s["phase"])
        scale = 1.0 / (2.0 * s["z"])  # metres at depth z to fractions of the frame's height (90° lens)
        s["u"] = np.mod(s["u"] + (s["wind"] + sway) * scale / aspect, 1.0)
        s["v"] = np.mod(s["v"] + s["fall"] * scale, 1.0)

    def _splat(self, h: int, w: int, depth: torch.Tensor) -> torch.Tensor:
        """Alpha (B, H, W) of the particles as Gaussian discs, hidden where the scene is nearer than they are.

        numpy on purpose: a frame is a few thousand tiny array operations, where torch's per-op cost dominates.
        """
        s, p = self._state, KINDS[self.kind].particles
        batch, n = s["u"].shape
        alpha = np.zeros(batch * h * w)
        if n:
            flat_depth = depth.detach().reshape(-1).cpu().numpy()
            r_px = p.radius / (2.0 * s["z"]) * h
            sigma = np.clip(r_px, 0.5, STENCILS[-1] / 2)
            peak = p.opacity * np.minimum(1.0, (r_px / np.maximum(r_px, 0.5)) ** 2)  # sub-pixel ones fade
            # Stencil half-widths rounded up to a few sizes, so that a frame costs a few vectorised passes.
            reach = np.ceil(2.0 * sigma).astype(np.int64)
            reach = STENCILS[np.searchsorted(STENCILS, reach)]
            x, y = s["u"] * w, s["v"] * h
            rows = np.broadcast_to(np.arange(batch)[:, None], (batch, n))
            for k in np.unique(reach):
                sel = reach == k
                off = np.arange(-k, k + 1, dtype=np.float64)
                px, py, sg = x[sel][:, None, None], y[sel][:, None, None], sigma[sel][:, None, None]
                cx = np.floor(px) + off[None, None, :]
                cy = np.floor(py) + off[None, :, None]
                # A Gaussian tapered to zero at 2σ, so that the stencil's square never shows.
                g = np.exp(-((cx + 0.5 - px) ** 2 + (cy + 0.5 - py) ** 2) / (2 * sg * sg))
                weight = peak[sel][:, None, None] * np.maximum(g - TAPER, 0.0) / (1 - TAPER)
                index = ((rows[sel][:, None, None] * h + np.mod(cy, h).astype(np.int64)) * w
                         + np.mod(cx, w).astype(np.int64))
                weight = weight * (flat_depth[index] > s["z"][sel][:, None, None])
                alpha += np.bincount(index.ravel(), weights=weight.ravel(), minlength=alpha.size)
        out = torch.from_numpy(np.minimum(alpha, 1.0).astype(np.float32)).reshape(batch, h, w)
        return out.to(depth.device)


class WeatherMix(Weather):
    """A weather drawn afresh at every reset (every decision map) from `weathers`, uniformly over the list, so
    that repeating a name weighs it: `WeatherMix([("none", 0), ("none", 0), ("fog", 0.3)])` is clear two maps in
    three. For training a camera across weathers (`env.weather=none+snow15+fog30`, `weather_from_name`): the
    paper trains in clear weather only, and a head that never saw weather reads light dust as walls and empties
    in fog (docs/results.md, "A camera trained across weathers").

    The draw and the particles come from one generator (`seed`), so a seed gives one sequence of weathers and an
    exact resume replays it (envs/recording.py restores that generator). A batched env's elements share the draw
    of each reset; a partial reset redraws it for all of them.
    """

    def __init__(self, weathers, *, seed: int = 0, **kwargs) -> None:
        weathers = [(str(kind), float(intensity)) for kind, intensity in weathers]
        if not weathers:
            raise ValueError("WeatherMix needs at least one (kind, intensity); got none")
        for kind, intensity in weathers:
            _check(kind, intensity)
        super().__init__("none", 0.0, seed=seed, **kwargs)
        self.weathers = tuple(weathers)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({', '.join(f'{k}{round(i * 100)}' for k, i in self.weathers)})"

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        kind, intensity = self.weathers[int(self._rng.integers(len(self.weathers)))]
        if (kind, intensity) != (self.kind, self.intensity):
            self.kind, self.intensity, self._state = kind, intensity, None  # another kind's particles don't carry
        return super()._reset(tensordict, tensordict_reset)


def _weather_params(name) -> tuple[str, float]:
    if isinstance(name, str) and name in PRESETS:
        return PRESETS[name]
    match = re.fullmatch(r"(snow|dust|fog)(\d{1,3})", name) if isinstance(name, str) else None
    if match is None or int(match[2]) > 100:
        raise ValueError(f"weather must be one of {', '.join(WEATHER_NAMES)}, or snow, dust or fog with a "
                         f"percentage 0-100 (e.g. fog45), or such names joined by + (a mix drawn per decision "
                         f"map, e.g. none+fog15+dust30); got {name!r}")
    return match[1], int(match[2]) / 100


def weather_from_name(name: str, **kwargs) -> Weather:
    """A weather by name: the paper's snow15, snow30, dust15, dust30, fog15, fog30, or none; or any kind at a whole
    percentage, e.g. fog5 or dust45 (intensity sweeps); or names joined by `+`, a `WeatherMix` drawn per decision
    map (`none+none+fog15`: clear two maps in three). kwargs: `Weather`."""
    if isinstance(name, str) and "+" in name:
        return WeatherMix([_weather_params(part) for part in name.split("+")], **kwargs)
    kind, intensity = _weather_params(name)
    return Weather(kind, intensity, **kwargs)


__all__ = ["KOSCHMIEDER", "WEATHER_KINDS", "WEATHER_NAMES", "Weather", "WeatherMix", "scatter", "visibility",
           "weather_from_name"]
