"""Policy weights in a safe format: a policy rebuilt from its record, its weights read
without running code from the file.

An SB3 zip holds cloudpickled objects (its policy class, spaces, schedules), so loading
one runs code from the file. The safe format is two files instead:

- ``<name>.pt``: the policy's ``state_dict`` (tensors only) saved with ``torch.save`` and
  read with ``torch.load(weights_only=True)``, torch's restricted loader that builds
  tensors and plain containers and refuses everything else;
- the agent record (:mod:`baselines.rl.record`) with ``policy``: :func:`policy_spec`, what
  rebuilding the network takes, in plain JSON: the policy class by name from
  :data:`POLICY_CLASSES`, the observation and action spaces (bounds, shape, dtype) and
  ``policy_kwargs`` in RL Zoo's string form (:func:`~baselines.rl.hyperparams.
  format_policy_kwargs`, parsed back by the same whitelist as the YAML files).

:func:`load_policy` checks everything a file could make it allocate before it imports torch
(the file's size, the record's network against the values the file's zip directory says it
stores), then reads the tensors and builds the network: SB3's plain MLP policies as
:class:`baselines.rl.policy_net.PolicyNet` (SB3's layers and ``predict`` without SB3 and
without a random initialisation: the actions of the SB3 zip, bit for bit), any other as the
algorithm builds it (``policy_class(observation_space, action_space, lr_schedule,
**policy_kwargs)``) with the weights loaded over it.
"""

from __future__ import annotations

import hashlib
import io
import itertools
import math
import zipfile
from pathlib import Path
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np

from baselines.outputs import write_bytes
from baselines.rl.hyperparams import (
    algo_class,
    check_algo,
    format_policy_kwargs,
    parse_policy_kwargs,
)
from synthesis.npz_io import UntrustedFileError, read_regular_file

if TYPE_CHECKING:
    from stable_baselines3.common.base_class import BaseAlgorithm
    from stable_baselines3.common.policies import BasePolicy

__all__ = [
    "MAX_CRITICS",
    "MAX_LAYERS",
    "MAX_WEIGHTS_BYTES",
    "POLICY_CLASSES",
    "SPARE_PARAMETERS",
    "WEIGHTS_SUFFIX",
    "load_policy",
    "network_size",
    "policy_spec",
    "save_weights",
    "stored_parameters",
]

WEIGHTS_SUFFIX = ".pt"
"""Suffix of a safe weights file."""
POLICY_CLASSES = ("MlpPolicy", "MultiInputPolicy")
"""Policy classes (SB3 aliases of each algorithm) a record may name (``MultiInputPolicy``:
the goal env's Dict observations)."""
_DTYPES = ("float32", "float64")
MAX_SPACE_SIZE = 100_000
"""Most entries a recorded observation or action space may have."""
MAX_WEIGHTS_BYTES = 64 * 2**20
"""Largest weights file read (64 MiB; ``docs/reliability.md`` lists the limits)."""
MAX_LAYERS = 64
"""Most hidden layers of one head of a recorded ``net_arch``."""
MAX_CRITICS = 64
"""Largest recorded ``n_critics`` (SB3's default is 2)."""
SPARE_PARAMETERS = 1_000_000
"""A recorded network is built only if it needs at most 4 times the values its weights file
stores, plus this many (what the file may legitimately lack)."""


def _box_to_dict(space: gym.Space) -> dict[str, Any]:
    if not isinstance(space, gym.spaces.Box) or str(space.dtype) not in _DTYPES:
        raise ValueError(f"only float Box spaces can be recorded, got {space}")

    def bound(values: np.ndarray) -> float | list[float]:
        flat = values.astype(np.float64).ravel()
        return float(flat[0]) if flat.size and np.all(flat == flat[0]) else flat.tolist()

    return {
        "shape": list(space.shape),
        "dtype": str(space.dtype),
        "low": bound(space.low),
        "high": bound(space.high),
    }


def _space_to_dict(space: gym.Space) -> dict[str, Any]:
    """A float Box, or a Dict of them (``{"dict": {key: box}}``), as plain JSON."""
    if isinstance(space, gym.spaces.Dict):
        return {"dict": {str(k): _box_to_dict(s) for k, s in space.spaces.items()}}
    return _box_to_dict(space)


def _space_from_dict(d: Any, what: str) -> gym.Space:
    """The space :func:`_space_to_dict` wrote."""
    if isinstance(d, dict) and "dict" in d:
        if not isinstance(d["dict"], dict) or not d["dict"]:
            raise ValueError(f"bad {what} in the policy description: an empty or bad Dict")
        space = gym.spaces.Dict(
            {str(k): _box_from_dict(v, f"{what}[{k!r}]") for k, v in d["dict"].items()}
        )
        if gym.spaces.flatdim(space) > MAX_SPACE_SIZE:
            raise ValueError(f"bad {what} in the policy description: over {MAX_SPACE_SIZE} entries")
        return space
    return _box_from_dict(d, what)


def _box_from_dict(d: Any, what: str) -> gym.spaces.Box:
    try:
        shape = tuple(int(n) for n in d["shape"])
        if not shape or min(shape) < 1 or math.prod(shape) > MAX_SPACE_SIZE:
            raise ValueError(f"shape {shape} is not 1 to {MAX_SPACE_SIZE} entries")
        dtype = str(d["dtype"])
        if dtype not in _DTYPES:
            raise ValueError(f"dtype {dtype!r} is not one of {_DTYPES}")
        low, high = (
            np.broadcast_to(np.asarray(d[k], dtype=np.float64), shape).astype(dtype)
            for k in ("low", "high")
        )
        return gym.spaces.Box(low, high, shape, dtype)
    except (KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"bad {what} in the policy description: {exc}") from None


def policy_spec(model: BaseAlgorithm) -> dict[str, Any]:
    """The record's ``policy`` entry of an SB3 algorithm: what :func:`load_policy` needs.

    Raises:
        ValueError: for a policy class not in :data:`POLICY_CLASSES`, spaces that are not
            float boxes, or ``policy_kwargs`` that cannot be written safely (classes other
            than the whitelisted activations and optimizers, functions, objects).
    """
    from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm

    aliases = type(model).policy_aliases
    name = next((a for a in POLICY_CLASSES if aliases.get(a) is type(model.policy)), None)
    if name is None:
        raise ValueError(
            f"{type(model.policy).__name__} cannot be recorded: the policy class must be one "
            f"of {POLICY_CLASSES}"
        )
    kwargs = dict(model.policy_kwargs)
    if isinstance(model, OnPolicyAlgorithm):  # the on-policy algorithms pass it separately
        kwargs["use_sde"] = bool(model.use_sde)
    return {
        "class": name,
        "observation_space": _space_to_dict(model.observation_space),
        "action_space": _box_to_dict(model.action_space),
        "kwargs": format_policy_kwargs(kwargs),
    }


def save_weights(policy: BasePolicy, path: str | Path) -> str:
    """Write ``policy``'s ``state_dict`` (tensors only) to ``path`` atomically; return the
    file's SHA-256 (64 hex digits)."""
    import torch

    state = {k: v.detach().cpu().contiguous() for k, v in policy.state_dict().items()}
    buffer = io.BytesIO()
    torch.save(state, buffer)
    data = buffer.getvalue()
    write_bytes(path, data)
    return hashlib.sha256(data).hexdigest()


def _read_weights(path: Path, sha256: str | None) -> bytes:
    """The bytes of the weights file ``path`` (a regular file within
    :data:`MAX_WEIGHTS_BYTES`), checked against ``sha256`` if given; no torch."""
    try:
        data = read_regular_file(path, MAX_WEIGHTS_BYTES)
    except UntrustedFileError as exc:
        raise ValueError(f"{path}: {exc} (the weights file limit, MAX_WEIGHTS_BYTES)") from None
    if sha256 is not None and hashlib.sha256(data).hexdigest() != sha256:
        raise ValueError(f"{path}: the weights are not the ones its record names (SHA-256)")
    return data


def declared_bytes(data: bytes, path: Path) -> int:
    """The bytes the members of the weights file ``data`` (torch's zip format, the one
    ``torch.save`` writes) declare, read from its zip directory without torch: an upper
    bound of the values its tensors can store (one byte each at the least).

    Raises:
        ValueError: for a file that is not such a zip archive, a member that is compressed
            (``torch.save`` stores them) or members that declare more bytes than the file
            holds.
    """
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as archive:
            infos = archive.infolist()
    except (zipfile.BadZipFile, ValueError, EOFError) as exc:
        raise ValueError(
            f"{path}: not a weights file (tensors only, in torch.save's zip format): {exc}"
        ) from None
    packed = [i.filename for i in infos if i.compress_type != zipfile.ZIP_STORED]
    if packed:
        raise ValueError(f"{path}: not a weights file: compressed members {packed[:3]}")
    total = sum(i.file_size for i in infos)
    if total > len(data):
        raise ValueError(
            f"{path}: not a weights file: its members declare {total} bytes, the file "
            f"holds {len(data)}"
        )
    return total


def _read_state(data: bytes, path: Path) -> dict[str, Any]:
    """The tensors of the weights file ``path`` whose bytes are ``data``."""
    import torch

    try:
        state = torch.load(io.BytesIO(data), map_location="cpu", weights_only=True)
    except Exception as exc:  # any failure of the restricted loader: not a weights file
        raise ValueError(f"{path}: not a weights file (tensors only): {exc}") from None
    if not isinstance(state, dict) or not all(
        isinstance(k, str) and isinstance(v, torch.Tensor) for k, v in state.items()
    ):
        raise ValueError(f"{path}: not a weights file: expected a dict of named tensors")
    for name, tensor in state.items():
        if tensor.numel() > _stored_values(tensor):
            raise ValueError(
                f"{path}: not a weights file: tensor {name!r} is a view of fewer stored "
                f"values than it has entries (an expanded tensor)"
            )
    return state


def _stored_values(tensor: Any) -> int:
    """The number of values of ``tensor``'s dtype its storage really holds."""
    return tensor.untyped_storage().nbytes() // max(tensor.element_size(), 1)


def stored_parameters(state: dict[str, Any]) -> int:
    """Values the tensors of ``state`` really store: each storage counted once, whatever the
    tensors' declared shapes (an expanded tensor declares more entries than it stores)."""
    storages = {}
    for tensor in state.values():
        storages[tensor.untyped_storage().data_ptr()] = _stored_values(tensor)
    return sum(storages.values())


def _layer_widths(widths: Any, arch: Any) -> list[int]:
    """``widths`` as a list of at most :data:`MAX_LAYERS` positive layer widths."""
    if (
        not isinstance(widths, list | tuple)
        or len(widths) > MAX_LAYERS
        or not all(isinstance(w, int) and not isinstance(w, bool) and w >= 1 for w in widths)
    ):
        raise ValueError(
            f"net_arch {arch!r} is not lists of at most {MAX_LAYERS} positive layer widths"
        )
    return list(widths)


def _mlp_size(n_in: int, widths: list[int], n_out: int) -> int:
    """Parameters (weights and biases) of an MLP from ``n_in`` through ``widths`` to
    ``n_out``."""
    dims = [n_in, *widths, n_out]
    return sum(a * b + b for a, b in itertools.pairwise(dims))


def network_size(algo: str, kwargs: dict[str, Any], n_obs: int, n_act: int) -> int:
    """A lower bound of the parameters of the policy that ``kwargs`` describe for ``algo``
    between ``n_obs`` observation entries and ``n_act`` actions, from every field that sizes
    it: ``net_arch`` (its heads, layers and widths) and, off-policy, ``n_critics`` critics
    of the ``qf`` head, each with its target copy.

    Raises:
        ValueError: for ``net_arch`` that is not lists of at most :data:`MAX_LAYERS`
            positive widths, or ``n_critics`` not an integer in 1..:data:`MAX_CRITICS`.
    """
    arch = kwargs.get("net_arch") or []
    if isinstance(arch, dict):
        heads = {str(k): _layer_widths(v, arch) for k, v in arch.items()}
    else:
        widths = _layer_widths(arch, arch)
        heads = {"pi": widths, "vf": widths, "qf": widths}
    size = _mlp_size(n_obs, heads.get("pi", []), n_act)
    if algo == "ppo":
        return size + _mlp_size(n_obs, heads.get("vf", []), 1)
    n_critics = kwargs.get("n_critics", 2)
    if (
        not isinstance(n_critics, int)
        or isinstance(n_critics, bool)
        or not 1 <= n_critics <= MAX_CRITICS
    ):
        raise ValueError(f"n_critics must be an integer from 1 to {MAX_CRITICS}, got {n_critics!r}")
    return size + 2 * n_critics * _mlp_size(n_obs + n_act, heads.get("qf", []), 1)


def load_policy(
    algo: str, spec: dict[str, Any], path: str | Path, sha256: str | None = None
) -> BasePolicy:
    """The policy that ``spec`` (:func:`policy_spec`) describes, with the weights of
    ``path`` (a :data:`WEIGHTS_SUFFIX` file), on the CPU, in evaluation mode: a
    :class:`~baselines.rl.policy_net.PolicyNet` for SB3's plain MLP policies
    (:func:`~baselines.rl.policy_net.supported`; SB3's layer names, ``state_dict`` and
    ``predict``), else SB3's own policy class.

    Nothing from the file runs: the network is built from the JSON description and the
    file is read with ``torch.load(weights_only=True)``. Torch is imported only once the
    record's network fits what the file's zip directory declares (so a crafted file is
    refused in a process that holds neither torch nor SB3). SB3's policy is built on one
    torch thread (its random initialisation, which the weights then replace, is ~30x
    slower on a busy machine's thread pool); the caller's thread count is restored.

    Args:
        algo: ``"ppo"``, ``"sac"`` or ``"td3"``.
        spec: the record's ``policy`` entry.
        path: the weights file.
        sha256: the file's SHA-256 from the record, checked before reading (None: not
            checked).

    Raises:
        ValueError: for a bad description, a file that is not a regular file of at most
            :data:`MAX_WEIGHTS_BYTES` in torch's zip format (stored members) holding
            tensors only (none expanded), a network that
            needs more than 4 times the values the file stores (plus
            :data:`SPARE_PARAMETERS`; :func:`network_size`), weights that do not fit the
            network, or a SHA-256 that does not match.
    """
    path = Path(path)
    algo = check_algo(algo)
    if not isinstance(spec, dict) or spec.get("class") not in POLICY_CLASSES:
        found = spec.get("class") if isinstance(spec, dict) else spec
        raise ValueError(f"{path}: policy class {found!r} is not one of {POLICY_CLASSES}")
    obs_space = _space_from_dict(spec.get("observation_space"), "observation_space")
    act_space = _box_from_dict(spec.get("action_space"), "action_space")
    text = spec.get("kwargs", "dict()")
    try:
        needed = network_size(
            algo,
            parse_policy_kwargs(text, resolve=False),
            gym.spaces.flatdim(obs_space),
            math.prod(act_space.shape),
        )
    except ValueError as exc:
        raise ValueError(f"{path}: bad policy description: {exc}") from None
    data = _read_weights(path, sha256)
    # Before torch: the file cannot store more values than its members declare bytes.
    _check_budget(path, needed, declared_bytes(data, path), "declares at most")
    state = _read_state(data, path)
    _check_budget(path, needed, stored_parameters(state), "holds")
    kwargs = parse_policy_kwargs(text)
    from baselines.rl import policy_net

    if policy_net.supported(algo, kwargs, obs_space, act_space):
        try:
            return policy_net.build(algo, obs_space, act_space, kwargs, state)
        except ValueError as exc:
            raise ValueError(f"{path}: {exc}") from None
    return _sb3_policy(algo, spec["class"], obs_space, act_space, kwargs, state, path)


def _check_budget(path: Path, needed: int, stored: int, how: str) -> None:
    """Refuse a recorded network of ``needed`` parameters for a file storing ``stored``
    values (see :data:`SPARE_PARAMETERS`): a crafted record, whose network is not built."""
    if needed > 4 * stored + SPARE_PARAMETERS:
        raise ValueError(
            f"{path}: the recorded network needs at least {needed} parameters, the file "
            f"{how} {stored}; not building it"
        )


def _sb3_policy(
    algo: str,
    name: str,
    obs_space: gym.Space,
    act_space: gym.spaces.Box,
    kwargs: dict[str, Any],
    state: dict[str, Any],
    path: Path,
) -> BasePolicy:
    """The SB3 policy ``name`` of ``algo`` with the weights ``state``, built as the
    algorithm builds it, on one torch thread."""
    import torch

    cls = algo_class(algo).policy_aliases[name]
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        policy = cls(obs_space, act_space, lambda _progress: 0.0, **kwargs)
        policy.load_state_dict(state, strict=True)
    except (RuntimeError, TypeError) as exc:
        raise ValueError(f"{path}: the weights do not fit the recorded policy: {exc}") from None
    finally:
        torch.set_num_threads(threads)
    policy.set_training_mode(False)
    return policy
