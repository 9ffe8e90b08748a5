"""Runtime helpers for fast CPU training: the C allocator's settings, and compiled functions
with an eager fallback.

PyTorch's CPU allocator has no cache: every intermediate tensor is a ``malloc`` and a
``free``. glibc serves allocations above its mmap threshold (128 KiB at start, raised
dynamically) with fresh ``mmap`` pages and returns freed memory at the top of the heap to
the OS above its trim threshold (also 128 KiB). An MO-MPO update makes megabyte-sized
temporaries (the target critic over B·N = 5120 state-action pairs), so each update then pays
thousands of page faults: measured on a 2-core virtual machine (where a fault is
expensive), the compiled bf16 target pass takes ~11 ms with glibc's defaults and ~5 ms with
the settings below (``python benchmarks/update_speed.py --allocator default``).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import dataclasses
import functools
import sys
import warnings
from collections.abc import Callable, Mapping

import numpy as np
import torch as th

# mallopt(3) parameters (glibc's malloc.h).
_M_TRIM_THRESHOLD = -1
_M_MMAP_THRESHOLD = -3

#: The speed options of :class:`~mompo_sb3.MOMPO` together (docs/benchmarks.md): bf16 where the
#: device computes it natively (``"auto"``: :func:`native_bf16`), fp32 elsewhere, and the compiled update.
FAST_OPTIONS = {"bf16": "auto", "compile": "update"}
#: Named steps from the paper's fp32 update to the fast one, as the benchmarks compare them (bf16 forced on).
SPEED_VARIANTS = {
    "fp32": {},
    "bf16-target": {"bf16": "target"},
    "bf16-all": {"bf16": True},
    "bf16-all-compiled": {"bf16": True, "compile": "update"},
}


def native_bf16(device: th.device | str = "cpu") -> bool:
    """Whether ``device`` computes bfloat16 matrix products natively (fast).

    CUDA: ``torch.cuda.is_bf16_supported()``. CPU: AVX512-BF16 or AMX (Intel Sapphire Rapids and
    later, AMD Zen 4 and later). Elsewhere (AVX2-only x86 CPUs, ARM, MPS) False: there PyTorch emulates
    bf16, and the bf16 update measured ~10x slower than fp32 on an AVX2-only CPU (docs/benchmarks.md).
    """
    device = th.device(device)
    if device.type == "cuda":
        return bool(th.cuda.is_available() and th.cuda.is_bf16_supported())
    if device.type != "cpu":
        return False
    checks = [getattr(th.cpu, name, None) for name in ("_is_avx512_bf16_supported", "_is_amx_tile_supported")]
    return any(bool(check()) for check in checks if check is not None)


def check_bf16_option(value: object, name: str) -> bool | str:
    """``value`` as a ``bf16_*`` option (True, False or ``"auto"``); anything else is a ValueError naming it."""
    if isinstance(value, str) and value == "auto":
        return "auto"
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    raise ValueError(f"{name}={value!r} is not allowed; use True, False or 'auto' (bf16 where the device has it natively)")


#: The parts of MOMPO's update that ``MOMPO(bf16=...)`` can run in bfloat16: the target critic's pass over the B x N
#: sampled pairs, and the online critic's forward and backward.
BF16_PARTS = ("target", "critic")


def bf16_requests(value: object) -> dict[str, bool | str]:
    """``MOMPO(bf16=value)`` as one request (True, False or ``"auto"``) per part of :data:`BF16_PARTS`: ``False``
    none, ``True`` both, ``"auto"`` both where the device has bf16 natively, ``"target"`` or ``"critic"`` that part
    alone, or a mapping part -> request (``{"target": "auto"}``). Anything else is a ValueError naming it."""
    if isinstance(value, Mapping):
        unknown = sorted(set(value) - set(BF16_PARTS), key=str)
        if unknown:
            raise ValueError(f"bf16={dict(value)!r}: unknown part(s) {unknown}; the parts are {BF16_PARTS}")
        return {part: check_bf16_option(value.get(part, False), f"bf16_{part}") for part in BF16_PARTS}
    if isinstance(value, str) and value in BF16_PARTS:
        return {part: part == value for part in BF16_PARTS}
    if (isinstance(value, str) and value == "auto") or isinstance(value, (bool, np.bool_)):
        request = check_bf16_option(value, "bf16")
        return dict.fromkeys(BF16_PARTS, request)
    raise ValueError(
        f"bf16={value!r} is not allowed; use False, True (the target pass and the online critic), 'auto' (both, where "
        f"the device has bf16 natively), one part of {BF16_PARTS}, or a mapping part -> True/False/'auto'"
    )


def resolve_bf16(value: object, device: th.device | str, name: str) -> bool:
    """The effective setting of a ``bf16_*`` option on ``device``: ``"auto"`` is :func:`native_bf16`; ``True``
    keeps bf16, with a warning where the device emulates it (:func:`check_bf16_option` for bad values)."""
    value = check_bf16_option(value, name)
    if value == "auto":
        return native_bf16(device)
    if value and not native_bf16(device):
        where = th.backends.cpu.get_cpu_capability() if th.device(device).type == "cpu" else th.device(device).type
        warnings.warn(
            f"{name}=True on a device without native bf16 ({where}): bf16 is emulated there and the update is "
            f"several times slower than fp32 (about 10x measured on an AVX2-only CPU); {name}='auto' picks fp32 here",
            stacklevel=3,
        )
    return bool(value)


@dataclasses.dataclass
class CpuSettings:
    """Process-wide CPU settings that MOMPO and SACWithTeachers apply (not hyperparameters: they change
    speed, not results).

    :param flush_denormal: run updates with ``torch.set_flush_denormal(True)`` (denormal floats, common in
        ELU tails and Adam's moments, are very slow on x86 CPUs), set back when ``train`` returns; no effect
        where unsupported.
    :param tune_allocator: at a model's set-up, make glibc's malloc keep freed memory for reuse
        (:func:`tune_allocator`, once per process): without it each update's megabyte-sized temporaries cost
        thousands of page faults (about 2x slower updates, ``benchmarks/update_speed.py --allocator default``).
        Keeps up to 1 GiB of freed memory mapped; no effect without glibc.
    """

    flush_denormal: bool = True
    tune_allocator: bool = True


#: The settings in force (:func:`configure` changes them).
CPU_SETTINGS = CpuSettings()


def configure(*, flush_denormal: bool | None = None, tune_allocator: bool | None = None) -> CpuSettings:
    """Change :data:`CPU_SETTINGS` (``None``: keep); returns them. ``tune_allocator=False`` applies to models
    set up afterwards and cannot undo an earlier model's ``mallopt``."""
    for name, value in (("flush_denormal", flush_denormal), ("tune_allocator", tune_allocator)):
        if value is None:
            continue
        if not isinstance(value, (bool, np.bool_)):
            raise ValueError(f"{name}={value!r} is not allowed; use True or False")
        setattr(CPU_SETTINGS, name, bool(value))
    return CPU_SETTINGS


#: Allocations up to this size come from the heap, not from fresh mmap pages (glibc's maximum).
MMAP_THRESHOLD = 32 << 20
#: Free memory at the top of the heap is kept up to this size instead of being returned to the OS.
TRIM_THRESHOLD = 1 << 30


@functools.cache
def tune_allocator() -> bool:
    """Keep freed memory in glibc's heap for reuse (``mallopt``), once per process.

    Sets ``M_MMAP_THRESHOLD`` to 32 MiB and ``M_TRIM_THRESHOLD`` to 1 GiB, the same as running
    with ``MALLOC_MMAP_THRESHOLD_=33554432 MALLOC_TRIM_THRESHOLD_=1073741824``. The cost: up to
    1 GiB of freed memory stays mapped to the process (it is reused by later allocations).
    Returns True if the settings were applied, False where there is no glibc (macOS, Windows,
    musl) or it refused them; then nothing changes.
    """
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    return bool(mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD)) and bool(mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD))


class CompiledOrEager:
    """``fn`` compiled with ``torch.compile`` (static shapes), falling back to ``fn`` itself, with
    one warning, if compilation is unavailable or the compiled call fails (compilation happens
    at the first call). Errors of ``fn`` itself still surface: the eager retry raises them.
    """

    def __init__(self, fn: Callable, what: str) -> None:
        self.fn, self.what = fn, what
        self.compiled: Callable | None = None
        try:
            self.compiled = th.compile(fn, dynamic=False)
        except Exception as err:  # pragma: no cover - depends on the toolchain
            warnings.warn(f"torch.compile unavailable ({err}); {what} runs eager", stacklevel=2)

    @property
    def active(self) -> bool:
        """True while the compiled version is in use."""
        return self.compiled is not None

    def __call__(self, *args):
        if self.compiled is not None:
            try:
                return self.compiled(*args)
            except Exception as err:
                warnings.warn(f"torch.compile failed ({type(err).__name__}: {err}); {self.what} runs eager", stacklevel=2)
                self.compiled = None
        return self.fn(*args)
