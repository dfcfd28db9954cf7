"""``device="auto"``: CUDA when torch sees a GPU, else the CPU. The stages resolve it once and
record what they ran on in their summaries."""

from __future__ import annotations

from splatscan.errors import InputError


def check_device_name(name: str, *, flag: str = "--device") -> None:
    """Refuse a device name that is none of auto, cpu, cuda, cuda:N (without asking torch)."""
    if name not in ("auto", "cpu", "cuda") and not (name.startswith("cuda:") and name[5:].isdigit()):
        raise InputError(f"{flag} {name!r}: expected auto, cpu, cuda or cuda:N")


def resolve_device(name: str, *, flag: str = "--device") -> str:
    """``auto`` → ``cuda`` or ``cpu``; ``cpu``, ``cuda`` and ``cuda:N`` are checked (a CUDA
    device on a machine without one is refused with what to pass instead)."""
    check_device_name(name, flag=flag)
    if name == "cpu":
        return name
    import torch

    available = torch.cuda.is_available()
    if name == "auto":
        return "cuda" if available else "cpu"
    if not available:
        raise InputError(f"{flag} {name}: torch sees no CUDA GPU on this machine; use {flag} cpu (or auto)")
    return name
