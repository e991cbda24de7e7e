"""The torch side of hdsumo's drivers: where a run or a policy computes (its device), the networks
(:func:`mlp` and the bounds of their sizes), and saving and loading tensors safely (CPU tensors, whole files,
nothing pickled). :class:`~hdsumo.agents.common.TorchPolicy` is a policy built on these.
"""

from __future__ import annotations

import io
import pickle
import re
import struct
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import torch
from torch import nn

from hdsumo.common.atomic import write_bytes
from hdsumo.common.checks import check_count

# Bounds of the network sizes that a config (--config JSON, a protocol) or a downloaded policy.json sets:
# checked before any network is built, so that a typo or a crafted file is refused by name instead of asking
# torch for gigabytes. Generous: the defaults are (128, 128) to (256, 256) networks. The training sizes'
# bounds are hdsumo.agents.common's.
MAX_HIDDEN_LAYERS = 8
MAX_LAYER_WIDTH = 4096  # 8 such layers: 134 M weights (0.5 GB), far past any highway driver


def check_hidden(name: str, value: Any, min_layers: int = 0) -> tuple[int, ...]:
    """Hidden layer widths as a tuple; raises ValueError naming ``name`` unless it is a list of at most
    :data:`MAX_HIDDEN_LAYERS` whole numbers from 1 to :data:`MAX_LAYER_WIDTH`."""
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
        raise ValueError(f"{name} must be a list of layer widths, got {value!r}")
    if not min_layers <= len(value) <= MAX_HIDDEN_LAYERS:
        raise ValueError(
            f"{name} must hold {min_layers} to {MAX_HIDDEN_LAYERS} layer widths, got {len(value)}"
        )
    return tuple(check_count(f"{name}[{i}]", w, 1, MAX_LAYER_WIDTH) for i, w in enumerate(value))


# ----------------------------------------------------------------------------- devices

DEVICE_NAMES = "auto, cpu, cuda or cuda:N"
_DEVICE = re.compile(r"auto|cpu|cuda(:\d+)?")


def check_device(name: str) -> str:
    """A device name as configs keep it (``auto``, ``cpu``, ``cuda``, ``cuda:N``), checked for its form only:
    a config naming CUDA stays readable on a machine without one (``--resume`` there picks its own).

    Raises:
        ValueError: any other name.
    """
    text = str(name).strip().lower()
    if not _DEVICE.fullmatch(text):
        raise ValueError(f"device must be {DEVICE_NAMES}, got {name!r}")
    return text


def resolve_device(name: str | torch.device) -> torch.device:
    """The torch device a run or a policy uses: ``auto`` is CUDA when torch sees a GPU, else the CPU;
    ``cpu``; ``cuda`` or ``cuda:N``, which must exist here. A :class:`torch.device` is taken as it is.

    Raises:
        ValueError: an unknown name, or CUDA asked for where torch has none (a CPU-only build, or no GPU
            visible); the message names the device option.
    """
    if isinstance(name, torch.device):
        return name
    text = check_device(name)
    if text == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if text.startswith("cuda"):
        if not torch.cuda.is_available():
            raise ValueError(
                f"device {text!r}: CUDA is not available to torch here (a CPU-only torch build, or no GPU "
                f"visible); choose device 'cpu', or 'auto' (CUDA where there is one)"
            )
        index = int(text.partition(":")[2] or 0)
        if index >= (count := torch.cuda.device_count()):
            raise ValueError(f"device {text!r}: torch sees {count} CUDA device(s) here")
    return torch.device(text)


def on_cpu(obj: Any) -> Any:
    """``obj`` (tensors in dicts, lists and tuples, as state dicts hold them) with every tensor on the CPU,
    so that a file saved on a GPU loads anywhere. Containers whose tensors are all on the CPU come back as
    they are: a CPU run saves the bytes it always saved."""
    if isinstance(obj, torch.Tensor):
        return obj.cpu()
    if isinstance(obj, dict):
        moved = {k: on_cpu(v) for k, v in obj.items()}
        if all(moved[k] is v for k, v in obj.items()):
            return obj
        out = type(obj)(moved)  # an OrderedDict stays one
        if hasattr(obj, "_metadata"):  # nn.Module.state_dict's layer versions, read by load_state_dict
            out._metadata = obj._metadata  # type: ignore[attr-defined]
        return out
    if type(obj) in (list, tuple):
        items = [on_cpu(v) for v in obj]
        return obj if all(a is b for a, b in zip(items, obj, strict=True)) else type(obj)(items)
    return obj


# ----------------------------------------------------------------------------- torch building blocks

WEIGHTS_FILE = "weights.pt"

ACTIVATIONS: dict[str, type[nn.Module]] = {"relu": nn.ReLU, "tanh": nn.Tanh, "elu": nn.ELU}


def mlp(in_dim: int, hidden: Sequence[int], out_dim: int, activation: str = "relu") -> nn.Sequential:
    """Fully connected network ``in_dim -> hidden... -> out_dim``, no activation on the output."""
    if activation not in ACTIVATIONS:
        raise ValueError(f"activation must be one of {sorted(ACTIVATIONS)}, got {activation!r}")
    layers: list[nn.Module] = []
    for width in hidden:
        layers += [nn.Linear(in_dim, int(width)), ACTIVATIONS[activation]()]
        in_dim = int(width)
    layers.append(nn.Linear(in_dim, out_dim))
    return nn.Sequential(*layers)


def save_torch(obj: Any, path: Path) -> None:
    """``torch.save`` of CPU tensors (:func:`on_cpu`) into memory, then written whole
    (:func:`hdsumo.common.atomic.write_bytes`), so that an interrupted save never leaves a torn file; torch's
    own file writer would report a full disk as a RuntimeError that does not say so."""
    buffer = io.BytesIO()
    torch.save(on_cpu(obj), buffer)
    write_bytes(path, buffer.getvalue())


def first_line(err: BaseException) -> str:
    """An exception's message, first line only (torch's run to pages), or its type's name."""
    return (str(err).strip().splitlines() or [type(err).__name__])[0]


# what torch.load raises on a file that is not one torch.save wrote of tensors; a file of a few bytes
# reaches its unpickler's stack as an IndexError (b"torn") or its number reader as a struct.error
# (b"\x80\x02J\x01": a truncated integer)
_UNREADABLE = (
    pickle.UnpicklingError, RuntimeError, EOFError, OSError, ValueError, TypeError, IndexError, KeyError,
    AttributeError, struct.error,
)  # fmt: skip


def load_torch(path: Path) -> Any:
    """What :func:`save_torch` wrote: tensors and plain containers only.

    ``weights_only`` refuses pickled objects, which could run any code while loading (run folders travel
    between people).

    Raises:
        FileNotFoundError: no such file.
        ValueError: the file holds anything else, or is corrupt; the message names it.
    """
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except FileNotFoundError:
        raise
    except _UNREADABLE as err:
        # torch's own text says little here and suggests weights_only=False, which must never be done
        raise ValueError(
            f"{path}: not loaded: truncated or corrupt, or holding other objects than the tensors hdsumo "
            f"saves ({type(err).__name__})"
        ) from None
