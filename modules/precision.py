"""The learner's numeric precision: bf16 autocast where the hardware runs bf16 natively, fp32 elsewhere (issue 12).

bf16 keeps fp32's 8-bit exponent, so Q-values, rewards and gradients need no loss scaling; it keeps only 8 bits
of significand (unit roundoff 2^-8 ≈ 3.9e-3). Only the network passes run in bf16 (``torch.autocast``: convs,
dense layers and PReLU take bf16 copies of the fp32 weights and accumulate in fp32); the network's outputs are
cast back to fp32 (:func:`float_outputs`), so the TD target, the MSE and the gradients reaching the parameters
are fp32, and the parameters and Adam's moments stay fp32. With bf16 the conv weights are also stored
channels_last (:func:`use_channels_last`), which measured about twice as fast again for the bf16 update on a
Sapphire Rapids CPU; the one-channel frame needs no conversion (an ``(N, 1, H, W)`` tensor is already
channels_last).

``python benchmarks/learner.py --part precision`` measures fp32, bf16 and bf16 + channels_last side by side, for the
update (batch 32) and for acting (one frame).
"""

from __future__ import annotations

from contextlib import AbstractContextManager, nullcontext
from pathlib import Path

import torch
from torch import nn

from modules.configs import PRECISIONS  # noqa: F401  (re-exported; defined torch-free beside the configs)

CPU_BF16_FLAGS = ("amx_bf16", "avx512_bf16")
"""/proc/cpuinfo flags of native bf16 arithmetic (AMX tiles, AVX512-BF16 dot products)."""

LOW_PRECISION = (torch.bfloat16, torch.float16)


def check_precision(name: str) -> str:
    """Return ``name`` if it is one of :data:`PRECISIONS`, else raise a one-line ValueError."""
    if name not in PRECISIONS:
        raise ValueError(f"precision must be one of {', '.join(PRECISIONS)}; got {name!r}")
    return name


def cpu_bf16_flags(cpuinfo: str | Path = "/proc/cpuinfo") -> set[str]:
    """Which of :data:`CPU_BF16_FLAGS` the CPU reports; without a readable ``cpuinfo``, torch's own probe."""
    try:
        text = Path(cpuinfo).read_text()
    except OSError:
        probe = getattr(torch.cpu, "_is_avx512_bf16_supported", None)
        return {"avx512_bf16"} if probe is not None and probe() else set()
    flags = set()
    for line in text.splitlines():
        if line.startswith("flags"):
            flags.update(line.partition(":")[2].split())
    return flags.intersection(CPU_BF16_FLAGS)


def resolve_precision(name: str, device: torch.device | str) -> str:
    """``"bf16"`` or ``"fp32"`` for ``name`` on ``device``.

    ``auto`` gives bf16 on a CPU with AMX-BF16 or AVX512-BF16 and on a GPU with native bf16 (Ampere and
    later), fp32 elsewhere. An explicit ``bf16`` is kept everywhere (on a CPU without native bf16 it runs, slowly).
    """
    check_precision(name)
    if name != "auto":
        return name
    device = torch.device(device)
    if device.type == "cpu":
        return "bf16" if cpu_bf16_flags() else "fp32"
    if device.type == "cuda":
        return "bf16" if torch.cuda.is_bf16_supported(including_emulation=False) else "fp32"
    return "fp32"


def autocast(precision: str, device: torch.device | str) -> AbstractContextManager:
    """``torch.autocast(device_type, dtype=torch.bfloat16)`` for ``"bf16"``, a null context for ``"fp32"``."""
    if precision not in ("fp32", "bf16"):
        raise ValueError(f"precision must be resolved to fp32 or bf16 first (resolve_precision); got {precision!r}")
    if precision == "fp32":
        return nullcontext()
    return torch.autocast(torch.device(device).type, dtype=torch.bfloat16)


def _cast_outputs_to_float(module: nn.Module, args: tuple, output: object) -> object:
    """Forward hook: the module's bf16 / fp16 outputs (a tensor, or the TensorDict entries it wrote) as fp32."""
    if isinstance(output, torch.Tensor):
        return output.float() if output.dtype in LOW_PRECISION else output
    for key in getattr(module, "out_keys", ()):
        value = output.get(key, None)
        if isinstance(value, torch.Tensor) and value.dtype in LOW_PRECISION:
            output.set(key, value.float())
    return output


def float_outputs(module: nn.Module) -> nn.Module:
    """Make ``module`` return fp32 whatever precision ran inside it (a forward hook; idempotent; picklable).

    Under autocast the last dense layer writes bf16 Q-values; cast back here, the loss's gather, argmax, TD
    arithmetic and MSE run in fp32 without touching the loss. Outside autocast the hook changes nothing.
    """
    if not any(hook is _cast_outputs_to_float for hook in module._forward_hooks.values()):
        module.register_forward_hook(_cast_outputs_to_float)
    return module


def use_channels_last(module: nn.Module) -> nn.Module:
    """Store ``module``'s 4-D weights (the conv kernels) channels_last, in place (parameters keep their identity)."""
    return module.to(memory_format=torch.channels_last)
