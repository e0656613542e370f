"""Weather transforms: the scattering law by hand, monotone contrast, seeded and coherent particles, what is left
untouched, batches and partial resets, clear errors."""

import math

import numpy as np
import pytest
import torch
from tensordict import TensorDict
from torchrl.envs import Compose, SerialEnv, TransformedEnv
from torchrl.envs.utils import check_env_specs

import envs
from envs import ForestEnv, Weather, default_transforms, weather_from_name
from envs.weather import KINDS, scatter, visibility

SMALL = dict(mission_distance=30.0, view_distance=15.0)


def _frame(env, seed=0):
    env.set_seed(seed)
    return env.reset()


def _bands(depths=(1.0, 2.0, 4.0, 7.0), size=32):
    """A black-and-white checkerboard in vertical bands, band k at planar depth depths[k]."""
    h, w = size, size * len(depths)
    yy, xx = np.meshgrid(np.arange(h), np.arange(w), indexing="ij")
    board = ((yy // 4 + xx // 4) % 2 * 255).astype(np.uint8)
    depth = np.repeat(np.asarray(depths, dtype=np.float32), size)[None].repeat(h, 0)
    return TensorDict(pixels=torch.from_numpy(np.repeat(board[..., None], 3, -1)), depth=torch.from_numpy(depth))


def _band_contrast(pixels: torch.Tensor, bands: int) -> np.ndarray:
    grey = pixels.float().mean(-1).numpy()
    return np.array([band.std() for band in np.split(grey, bands, axis=1)]) / 127.5


def test_scattering_law_by_hand():
    # Koschmieder: β = 3.912 / V, so at d = V the transmission is exp(-3.912) = 2 %.
    assert visibility("fog", 0.15, 20.0) == pytest.approx(17.0)
    assert visibility("fog", 0.30, 20.0) == pytest.approx(14.0)
    black = torch.zeros(1, 1, 3)
    out = scatter(black, torch.full((1, 1), 17.0), 17.0, (200, 200, 200))
    assert out[0, 0, 0].item() == pytest.approx(200 * (1 - 0.02), abs=0.01)
    # fog15 at 3 m in a 20 m world: t = exp(-3.912 * 3 / 17) = 0.5014; a white pixel keeps that share.
    white = torch.full((1, 1, 3), 255.0)
    t = math.exp(-3.912 * 3 / 17)
    assert t == pytest.approx(0.5014, abs=1e-4)
    out = scatter(white, torch.full((1, 1), 3.0), 17.0, (0, 0, 0))
    assert out[0, 0, 0].item() == pytest.approx(255 * t, rel=1e-5)


def test_fog_contrast_falls_monotonically_with_intensity_and_depth():
    td = _bands()
    contrasts = []
    for intensity in (0.0, 0.15, 0.3, 0.45, 0.6):
        out = Weather("fog", intensity, view_distance=20.0)(td.clone())
        c = _band_contrast(out["pixels"], 4)
        assert (np.diff(c) < 0).all(), f"contrast must fall with depth at intensity {intensity}: {c}"
        # The checkerboard's contrast is scaled by exactly t = exp(-β d).
        beta = 3.912 / ((1 - intensity) * 20.0)
        np.testing.assert_allclose(c, np.exp(-beta * np.array([1.0, 2.0, 4.0, 7.0])), atol=0.01)
        contrasts.append(c)
    assert (np.diff(np.array(contrasts), axis=0) < 0).all(), "contrast must fall with intensity at every depth"
    assert (td["pixels"] == _bands()["pixels"]).all()  # the input was a clone: nothing written back


def test_a_rendered_frame_loses_contrast_under_each_heavier_weather(env):
    td = _frame(env)
    grey = lambda t: t["pixels"].float().mean(-1).std().item()  # noqa: E731
    for kind in ("fog", "dust", "snow"):
        stds = [grey(Weather(kind, i, view_distance=15.0)._reset(td.empty(), td.clone())) for i in (0.15, 0.3, 0.6)]
        assert grey(td) > stds[0] > stds[1] > stds[2], (kind, stds)


def test_composes_before_default_transforms_and_keeps_specs(env):
    tenv = TransformedEnv(ForestEnv(**SMALL), Compose(Weather("fog", 0.30), default_transforms()))
    check_env_specs(tenv, seed=0)
    assert tenv.transform[0].view_distance == 15.0  # read from the depth spec of the env
    assert tenv.observation_spec == TransformedEnv(ForestEnv(**SMALL), default_transforms()).observation_spec
    plain = TransformedEnv(ForestEnv(**SMALL), default_transforms())
    plain.set_seed(0)
    tenv.set_seed(0)
    a, b = plain.reset(), tenv.reset()
    assert not torch.equal(a["image"], b["image"]) and b["image"].std() < a["image"].std()
    # A string from a config picks the same transform.
    named = weather_from_name("fog30")
    assert (named.kind, named.intensity) == ("fog", 0.30)
    # Any kind at a whole percentage, for intensity sweeps: dust45 is dust at 0.45, the same as Weather("dust", 0.45).
    swept = weather_from_name("dust45", view_distance=15.0)
    assert (swept.kind, swept.intensity) == ("dust", 0.45)
    bands = _bands()
    assert torch.equal(swept.apply(bands["pixels"], bands["depth"]),
                       Weather("dust", 0.45, view_distance=15.0).apply(bands["pixels"], bands["depth"]))
    tenv.close()
    plain.close()


def test_decision_map_rewards_and_obstacles_are_untouched():
    base, snowy = ForestEnv(seed=4, **SMALL), TransformedEnv(ForestEnv(seed=4, **SMALL), weather_from_name("snow30"))
    base.set_seed(2)
    snowy.set_seed(2)
    ra = base.rollout(25, break_when_any_done=False)
    actions = ra["action"]
    td = snowy.reset()
    differs = 0
    for t in range(25):
        td = snowy.step(td.set("action", actions[t]))
        for key in ("decision_map", "action_mask", "target_distance", "position", "outcome", "reward", "depth"):
            assert torch.equal(td["next", key], ra[t]["next", key]), key
        differs += not torch.equal(td["next", "pixels"], ra[t]["next", "pixels"])
        td = snowy.reset() if td["next", "done"].item() else td["next"].clone()
    assert differs == 25
    assert np.array_equal(base.core.blocked, snowy.base_env.core.blocked)
    base.close()
    snowy.close()


def test_weather_is_reproducible_under_a_seed(env):
    td = _frame(env)

    def run(weather, frames=4):
        out = [weather._reset(td.empty(), td.clone())["pixels"]]
        out += [weather._call(td.clone())["pixels"] for _ in range(frames)]
        return torch.stack(out)

    for name in ("snow30", "dust15"):
        a, b, c = (weather_from_name(name, seed=s, view_distance=15.0) for s in (7, 7, 8))
        first_a, first_b, first_c = run(a), run(b), run(c)
        assert torch.equal(first_a, first_b) and not torch.equal(first_a, first_c)
        # A reset draws a new field from the generator; set_seed starts the same sequence again.
        second = run(a)
        assert not torch.equal(second, first_a) and a.particles["frame"].item() == 4
        a.set_seed(7)
        assert torch.equal(run(a), first_a)


def test_a_mix_draws_its_weathers_per_reset_weighted_by_repeats_and_seeded(env):
    td = _frame(env)
    mix = weather_from_name("none+none+fog30+snow15", seed=3, view_distance=15.0)
    assert isinstance(mix, envs.WeatherMix) and mix.weathers == (("none", 0.0), ("none", 0.0), ("fog", 0.3),
                                                                  ("snow", 0.15))
    fog = Weather("fog", 0.3, view_distance=15.0)(td.clone())["pixels"]
    drawn = []
    for _ in range(400):
        out = mix._reset(td.empty(), td.clone())["pixels"]
        drawn.append((mix.kind, mix.intensity))
        # Each map is the drawn weather itself: clear untouched, fog exactly fog30's frame (fog has no particles).
        if mix.kind == "none":
            assert torch.equal(out, td["pixels"])
        elif mix.kind == "fog":
            assert torch.equal(out, fog)
        else:
            assert mix.particles["u"].shape[1] == round(2500 * 0.15)  # snow15's field, drawn for this map
        mix._call(td.clone())  # a step in between: the next reset still draws afresh
    share = {w: drawn.count(w) / len(drawn) for w in set(drawn)}
    # Uniform over the list: clear 2 of 4 (sd 0.025 over 400 draws), fog and snow 1 of 4 each.
    assert share[("none", 0.0)] == pytest.approx(0.5, abs=0.08)
    assert share[("fog", 0.3)] == pytest.approx(0.25, abs=0.07)
    assert share[("snow", 0.15)] == pytest.approx(0.25, abs=0.07)
    again = weather_from_name("none+none+fog30+snow15", seed=3, view_distance=15.0)
    assert [(again._reset(td.empty(), td.clone()), (again.kind, again.intensity))[1] for _ in range(50)] == drawn[:50]
    with pytest.raises(ValueError, match=r"joined by \+.*got 'hail20'"):
        weather_from_name("none+hail20")


def test_particles_move_coherently_between_frames(env):
    td = _frame(env)
    for name in ("snow15", "dust30"):
        weather = weather_from_name(name, view_distance=15.0)
        weather._reset(td.empty(), td.clone())
        steps = []
        for _ in range(3):
            before = {k: v.copy() for k, v in weather.particles.items()}
            weather._call(td.clone())
            after = weather.particles
            du = (after["u"] - before["u"] + 0.5) % 1.0 - 0.5  # unwrap the torus
            dv = (after["v"] - before["v"] + 0.5) % 1.0 - 0.5
            steps.append((du, dv))
            # Each particle moves by its own velocity over its depth: nearer ones faster, none by much.
            scale = 1 / (2 * before["z"])
            np.testing.assert_allclose(dv, before["fall"] * scale, atol=1e-12)
            assert np.abs(du).max() < 0.3 and np.abs(dv).max() < 0.3 and np.median(np.abs(du) + np.abs(dv)) < 0.03
        (du0, dv0), (du1, dv1) = steps[0], steps[1]
        if name.startswith("snow"):
            assert (dv0 > 0).all() and (dv1 > 0).all()  # every flake falls, frame after frame
            np.testing.assert_allclose(dv0, dv1)  # at a constant speed
        else:
            assert len(np.unique(np.sign(du0))) == 1 and np.array_equal(np.sign(du0), np.sign(du1))  # one wind
        # Coherence shows in the picture too: a frame matches the last one moved a pixel or three the way the
        # particles go (down for snow, with the wind for dust; nearer ones more, by parallax), not the other way,
        # and not an independent field.
        blank = TensorDict(pixels=torch.full((64, 64, 3), 90, dtype=torch.uint8), depth=torch.full((64, 64), 15.0))
        weather = weather_from_name(name, view_distance=15.0)
        before = weather._reset(blank.empty(), blank.clone())["pixels"].float().mean(-1)
        after = weather._call(blank.clone())["pixels"].float().mean(-1)
        fresh = weather_from_name(name, seed=99, view_distance=15.0)._reset(blank.empty(), blank.clone())
        corr = lambda a, b: np.corrcoef(a.numpy().ravel(), b.numpy().ravel())[0, 1]  # noqa: E731
        way = (1, 0) if name.startswith("snow") else (0, int(np.sign(weather.particles["wind"][0, 0])))
        along = max(corr(torch.roll(before, (way[0] * d, way[1] * d), (0, 1)), after) for d in (1, 2, 3))
        against = max(corr(torch.roll(before, (-way[0] * d, -way[1] * d), (0, 1)), after) for d in (1, 2, 3))
        independent = corr(before, fresh["pixels"].float().mean(-1))
        assert along > against + 0.05 and along > abs(independent) + 0.05, (name, along, against, independent)


def test_particles_hide_behind_nearer_scenery():
    near = TensorDict(pixels=torch.zeros(48, 48, 3, dtype=torch.uint8), depth=torch.full((48, 48), 0.2))
    out = weather_from_name("snow30", view_distance=20.0)._reset(near.empty(), near.clone())
    airlight = np.array(KINDS["snow"].airlight)
    t = math.exp(-3.912 * 0.2 / visibility("snow", 0.30, 20.0))
    np.testing.assert_allclose(out["pixels"].float().numpy(), np.broadcast_to(airlight * (1 - t), (48, 48, 3)),
                               atol=0.51)  # haze only: every flake (0.3 m or farther) is behind the wall


def test_batches_keep_one_field_each_and_partial_resets_redraw_only_theirs(env):
    td = torch.stack([_frame(env, 0), _frame(env, 0)])
    weather = weather_from_name("snow30", view_distance=15.0)
    out = weather._reset(td.empty(), td.clone())
    assert out["pixels"].shape == td["pixels"].shape and weather.particles["u"].shape[0] == 2
    assert not torch.equal(out["pixels"][0], out["pixels"][1])  # each element its own field
    weather._call(td.clone())
    kept = weather.particles["u"][1].copy()
    weather._reset(TensorDict(_reset=torch.tensor([[True], [False]]), batch_size=[2]), td.clone())
    assert np.array_equal(weather.particles["u"][1], kept) and weather.particles["frame"][0, 0] == 0
    # Inside a batched env too.
    serial = TransformedEnv(SerialEnv(2, lambda: ForestEnv(**SMALL)), Compose(weather_from_name("dust30"),
                                                                               default_transforms()))
    check_env_specs(serial, seed=0)
    serial.close()


def test_none_is_the_identity(env):
    td = _frame(env)
    out = weather_from_name("none")._reset(td.empty(), td.clone())
    assert torch.equal(out["pixels"], td["pixels"])


@pytest.mark.parametrize("call, message", [
    (lambda: weather_from_name("rain"),
     "weather must be one of snow15, snow30, dust15, dust30, fog15, fog30, "
     "none, or snow, dust or fog with a percentage 0-100 (e.g. fog45), or such names joined "
     "by + (a mix drawn per decision map, e.g. none+fog15+dust30); got 'rain'"),
    (lambda: weather_from_name("fog101"),
     "weather must be one of snow15, snow30, dust15, dust30, fog15, fog30, "
     "none, or snow, dust or fog with a percentage 0-100 (e.g. fog45), or such names joined "
     "by + (a mix drawn per decision map, e.g. none+fog15+dust30); got 'fog101'"),
    (lambda: Weather("rain", 0.15), "weather kind must be one of snow, dust, fog, none; got 'rain'"),
    (lambda: Weather("fog", 1.5), "weather intensity must be a number in [0, 1]; got 1.5"),
    (lambda: Weather("snow", -0.1), "weather intensity must be a number in [0, 1]; got -0.1"),
    (lambda: Weather("dust", float("nan")), "weather intensity must be a number in [0, 1]; got nan"),
    (lambda: Weather("fog", "0.3"), "weather intensity must be a number in [0, 1]; got '0.3'"),
    (lambda: Weather("fog", 0.3, view_distance=0), "view_distance must be a positive number of metres; got 0"),
])
def test_bad_names_and_intensities_fail_with_one_clear_line(call, message):
    with pytest.raises(ValueError) as err:
        call()
    assert str(err.value) == message


def test_fog_needs_a_matching_depth_buffer():
    td = TensorDict(pixels=torch.zeros(8, 8, 3, dtype=torch.uint8), depth=torch.ones(4, 4))
    with pytest.raises(ValueError, match=r"needs 'depth' of shape \(8, 8\).*Place it before resizing"):
        Weather("fog", 0.3, view_distance=20.0)(td)
    with pytest.raises(ValueError, match="Weather needs the view distance"):
        Weather("fog", 0.3)(TensorDict(pixels=torch.zeros(8, 8, 3, dtype=torch.uint8), depth=torch.ones(8, 8)))


def test_exported_from_envs():
    assert envs.WEATHER_NAMES == ("snow15", "snow30", "dust15", "dust30", "fog15", "fog30", "none")
    assert repr(envs.weather_from_name("dust15")) == "Weather(kind='dust', intensity=0.15)"


def test_an_env_seed_reseeds_the_weather_particles_as_well():
    # TorchRL's TransformedEnv.set_seed seeds only the base env; EnvFactory's env also restarts the weather's
    # particle generator (envs/factory.py, WeatherSeededEnv), so collector workers seeded apart snow apart.
    from envs import EnvConfig
    from envs.factory import EnvFactory

    factory = EnvFactory(env=EnvConfig(mission_distance=30.0, view_distance=10.0, max_steps=8), weather="snow30")
    env = factory()
    weather = next(t for t in env.transform if isinstance(t, Weather))
    for seed in (5, 6):
        env.set_seed(seed)
        fresh = np.random.default_rng([seed, 0x3EA7])  # Weather.set_seed's generator
        assert weather.seed == seed and weather._rng.random() == fresh.random()
    env.close()
