"""Algorithms and their hyperparameters, in RL Zoo's conventions.

- :data:`ALGOS`: the one table of algorithms, name -> SB3 class, as RL Zoo's (imported from
  SB3 on first use: this module imports neither SB3 nor torch, so the command line's
  ``--help`` and the checks of untrusted files run without them; :data:`ALGO_NAMES` are its
  keys);
- :func:`load_hyperparams`: the ``BasketThrow-v0`` entry of a YAML file in RL Zoo's format
  (``baselines/hyperparams/<algo>.yml``), read with ``yaml.safe_load`` (which understands
  the ``!!float`` tags of RL Zoo's files);
- :func:`parse_policy_kwargs`: RL Zoo writes ``policy_kwargs`` as a Python expression,
  ``"dict(net_arch=[256, 256], activation_fn=nn.ReLU)"``; this parses it without ``eval``:
  literals, ``dict(...)`` calls, activation classes of ``torch.nn`` and optimizers of
  ``torch.optim`` by name, nothing else; :func:`format_policy_kwargs` writes such a string;
- :func:`algo_kwargs`: the algorithm's keyword arguments from such an entry;
- :func:`env_wrappers`: the action transforms its ``env_wrapper`` lists, with their
  arguments (read in one place: :func:`baselines.rl.config.resolve_config` builds them).
"""

from __future__ import annotations

import ast
import keyword
import math
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any

from baselines.rl.defaults import ENV_ID, LIBRARY_BOX, RESIDUAL_LWR, WRAPPER_ALIASES

__all__ = [
    "ACTIVATIONS",
    "ALGOS",
    "ALGO_NAMES",
    "MAX_YAML_BYTES",
    "MAX_YAML_NODES",
    "OPTIMIZERS",
    "REPLAY_BUFFERS",
    "algo_class",
    "algo_kwargs",
    "check_algo",
    "env_wrappers",
    "format_policy_kwargs",
    "hyperparams_path",
    "load_hyperparams",
    "parse_policy_kwargs",
]

ACTIVATIONS = ("ELU", "GELU", "Identity", "LeakyReLU", "ReLU", "SELU", "SiLU", "Sigmoid", "Tanh")
"""The ``torch.nn`` classes ``policy_kwargs`` may name (as ``nn.X``, ``th.nn.X`` or
``torch.nn.X``)."""
_NN_PREFIXES = ("nn", "th.nn", "torch.nn")
OPTIMIZERS = ("Adam", "AdamW", "RMSprop", "SGD")
"""The ``torch.optim`` classes ``policy_kwargs`` may name (as ``th.optim.X``, ``torch.optim.X``
or ``optim.X``), e.g. for ``optimizer_class``."""
_OPTIM_PREFIXES = ("optim", "th.optim", "torch.optim")
_KEYWORDS = frozenset(keyword.kwlist)
REPLAY_BUFFERS = ("HerReplayBuffer", "baselines.rl.replay.RewardInfoHerReplayBuffer")
"""The replay buffer classes a YAML file's ``replay_buffer_class`` may name (RL Zoo's way of
asking for hindsight relabeling): SB3's ``HerReplayBuffer``, or its lean copy
:class:`baselines.rl.replay.RewardInfoHerReplayBuffer` (the same samples, faster)."""
_NOT_ALGO_KWARGS = (
    "n_envs",
    "n_timesteps",
    "policy",
    "env_wrapper",
    "normalize",
    "frame_stack",
    "callback",
    "vec_env_wrapper",
    "noise_type",
    "noise_std",
    "eval_freq",
    "checkpoint_freq",
    "log_interval",
)
"""Keys of an RL Zoo entry that configure the run, not the algorithm's constructor."""


MAX_YAML_BYTES = 2**20
"""Largest hyperparameter file read (1 MiB)."""
MAX_YAML_NODES = 100_000
"""Most nodes of a hyperparameter file with its aliases expanded (a 2 kB billion-laughs file
expands to 10^9)."""

ALGO_NAMES = ("ppo", "sac", "td3")
"""The algorithms' names, the keys of :data:`ALGOS` (known without importing SB3)."""


def _algos() -> dict[str, type]:
    from stable_baselines3 import PPO, SAC, TD3

    return {"ppo": PPO, "sac": SAC, "td3": TD3}


def __getattr__(name: str) -> Any:
    """:data:`ALGOS`, built from SB3 when first asked for (importing SB3 and torch)."""
    if name == "ALGOS":
        table = globals()["ALGOS"] = _algos()
        return table
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


ALGOS: dict[str, type]
"""The algorithms, as RL Zoo's ``ALGOS``: ``{"ppo": PPO, "sac": SAC, "td3": TD3}`` (SB3's
classes, imported on first access of this name)."""


def check_algo(algo: str) -> str:
    """``algo`` in lower case, one of :data:`ALGO_NAMES` (:data:`ALGOS`'s keys); imports
    nothing.

    Raises:
        ValueError: for another name.
    """
    name = str(algo).lower()
    if name not in ALGO_NAMES:
        raise ValueError(f"algo must be one of {ALGO_NAMES}, got {algo!r}")
    return name


def algo_class(algo: str) -> type:
    """The SB3 class of ``algo`` (``"ppo"`` -> ``stable_baselines3.PPO``; imports SB3)."""
    name = check_algo(algo)
    return (globals().get("ALGOS") or __getattr__("ALGOS"))[name]


def hyperparams_path(algo: str) -> Path:
    """The packaged YAML file of ``algo`` (``baselines/hyperparams/<algo>.yml``)."""
    return Path(str(resources.files("baselines") / "hyperparams" / f"{check_algo(algo)}.yml"))


def load_hyperparams(
    algo: str, path: str | Path | None = None, env_id: str = ENV_ID
) -> dict[str, Any]:
    """The ``env_id`` (``BasketThrow-v0``) entry of ``algo``'s YAML file (RL Zoo format).

    Args:
        algo: ``"ppo"``, ``"sac"`` or ``"td3"``.
        path: another file in the same format (default: :func:`hyperparams_path`).
        env_id: the entry to read (``"BasketThrowGoal-v0"``: the goal env, for HER).

    Returns:
        The raw entry: ``n_envs``, ``n_timesteps``, ``policy``, ``env_wrapper``, the
        algorithm's keyword arguments, ``policy_kwargs`` as a string, ...

    The file is read with ``yaml.safe_load``: tags that build Python objects
    (``!!python/object/apply:...``) are refused, nothing in the file runs. It must be a
    regular file of at most :data:`MAX_YAML_BYTES`, of at most :data:`MAX_YAML_NODES` nodes
    once its aliases are expanded.

    Raises:
        ValueError: if the file is not plain YAML (such tags included), is over the limits,
            or has no ``env_id`` entry.
    """
    import yaml

    from synthesis.npz_io import UntrustedFileError, read_regular_file

    p = hyperparams_path(algo) if path is None else Path(path)
    try:
        data = _safe_yaml(read_regular_file(p, MAX_YAML_BYTES))
    except UntrustedFileError as exc:
        raise ValueError(f"{p}: {exc}") from None
    except (yaml.YAMLError, RecursionError) as exc:
        raise ValueError(
            f"{p}: not a plain YAML hyperparameter file (only standard tags are read, none "
            f"that builds Python objects): {exc}"
        ) from None
    if not isinstance(data, dict) or not isinstance(data.get(env_id), dict):
        raise ValueError(f"{p}: no {env_id!r} entry in the hyperparameter file")
    return dict(data[env_id])


def _safe_yaml(raw: bytes) -> Any:
    """``yaml.safe_load`` of ``raw``, refusing a document of more than
    :data:`MAX_YAML_NODES` nodes once its aliases are expanded (a billion-laughs file)."""
    import yaml

    from synthesis.npz_io import UntrustedFileError

    loader = yaml.SafeLoader(raw)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        size = _expanded_size(node, {})
        if size > MAX_YAML_NODES:
            raise UntrustedFileError(
                f"its aliases expand to more than {MAX_YAML_NODES} nodes (a YAML alias "
                f"bomb); write the values out"
            )
        return loader.construct_document(node)
    finally:
        loader.dispose()


def _expanded_size(node: Any, sizes: dict[int, int]) -> int:
    """Nodes of the YAML ``node`` with every alias expanded (each shared node counted at each
    use), memoized in ``sizes``; stops counting past :data:`MAX_YAML_NODES`."""
    import yaml

    key = id(node)
    if key in sizes:
        return sizes[key]
    sizes[key] = MAX_YAML_NODES + 1  # a node inside itself (a recursive alias) is too big
    total = 1
    if isinstance(node, yaml.SequenceNode):
        children = node.value
    elif isinstance(node, yaml.MappingNode):
        children = [child for pair in node.value for child in pair]
    else:
        children = []
    for child in children:
        total += _expanded_size(child, sizes)
        if total > MAX_YAML_NODES:
            break
    sizes[key] = total
    return total


# ------------------------------------------------------------------ policy_kwargs
def _named_class(dotted: str, text: str, resolve: bool = True) -> type | str:
    """The activation (``nn.X``) or optimizer (``th.optim.X``) class ``dotted`` names (its
    dotted name itself, checked, if not ``resolve``)."""
    prefix, _, name = dotted.rpartition(".")
    if prefix in _NN_PREFIXES and name in ACTIVATIONS:
        if not resolve:
            return dotted
        import torch.nn

        return getattr(torch.nn, name)
    if prefix in _OPTIM_PREFIXES and name in OPTIMIZERS:
        if not resolve:
            return dotted
        import torch.optim

        return getattr(torch.optim, name)
    raise ValueError(
        f"policy_kwargs {text!r}: {dotted!r} is not allowed; names must be torch.nn "
        f"activations written nn.X with X in {ACTIVATIONS}, or torch.optim optimizers written "
        f"th.optim.X with X in {OPTIMIZERS}"
    )


def _dotted(node: ast.expr) -> str | None:
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        base = _dotted(node.value)
        return None if base is None else f"{base}.{node.attr}"
    return None


def _value(node: ast.expr, text: str, resolve: bool = True) -> Any:
    if isinstance(node, ast.Call):
        if (
            not isinstance(node.func, ast.Name)
            or node.func.id != "dict"
            or node.args
            or any(k.arg is None for k in node.keywords)
        ):
            raise ValueError(
                f"policy_kwargs {text!r}: only dict(key=value, ...) calls are allowed, got "
                f"{ast.get_source_segment(text, node)!r}"
            )
        return {k.arg: _value(k.value, text, resolve) for k in node.keywords}
    if isinstance(node, ast.Dict):
        if any(k is None for k in node.keys):
            raise ValueError(f"policy_kwargs {text!r}: ** unpacking is not allowed")
        return {
            _value(k, text, resolve): _value(v, text, resolve)
            for k, v in zip(node.keys, node.values, strict=True)
        }
    if isinstance(node, ast.List | ast.Tuple):
        items = [_value(e, text, resolve) for e in node.elts]
        return items if isinstance(node, ast.List) else tuple(items)
    dotted = _dotted(node)
    if dotted is not None:
        return _named_class(dotted, text, resolve)
    try:
        return ast.literal_eval(node)
    except (ValueError, TypeError, SyntaxError):
        raise ValueError(
            f"policy_kwargs {text!r}: {ast.get_source_segment(text, node)!r} is not a literal, "
            f"a dict(...) call or an nn activation"
        ) from None


def parse_policy_kwargs(text: str, resolve: bool = True) -> dict[str, Any]:
    """The dict that RL Zoo's ``policy_kwargs`` string stands for, parsed without ``eval``.

    Accepted: Python literals (numbers, strings, booleans, None, lists, tuples, dicts),
    ``dict(key=value, ...)`` calls, the activation classes :data:`ACTIVATIONS` written
    ``nn.ReLU`` (or ``th.nn.ReLU``, ``torch.nn.ReLU``) and the optimizers
    :data:`OPTIMIZERS` written ``th.optim.Adam`` (or ``torch.optim.Adam``, ``optim.Adam``).
    With ``resolve=False`` those names stay strings (checked against the same lists):
    nothing is imported, torch included (the size checks of an untrusted record).

    Raises:
        ValueError: for anything else (other calls, names, attributes, operators), naming
            the offending part.
    """
    if not isinstance(text, str):
        raise ValueError(f"policy_kwargs must be a string, got {type(text).__name__}")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        raise ValueError(f"policy_kwargs {text!r} is not a Python expression: {exc}") from None
    value = _value(tree.body, text.strip(), resolve)
    if not isinstance(value, dict):
        raise ValueError(f"policy_kwargs {text!r} must describe a dict")
    return value


def _class_name(cls: type) -> str:
    import torch.nn
    import torch.optim

    name = cls.__name__
    if name in ACTIVATIONS and getattr(torch.nn, name) is cls:
        return f"nn.{name}"
    if name in OPTIMIZERS and getattr(torch.optim, name) is cls:
        return f"th.optim.{name}"
    raise ValueError(
        f"{cls.__module__}.{name} cannot be written in policy_kwargs: only the activations "
        f"{ACTIVATIONS} and the optimizers {OPTIMIZERS} can"
    )


def _format(value: Any) -> str:
    if isinstance(value, type):
        return _class_name(value)
    if isinstance(value, dict):
        if all(isinstance(k, str) and k.isidentifier() and k not in _KEYWORDS for k in value):
            return "dict(" + ", ".join(f"{k}={_format(v)}" for k, v in value.items()) + ")"
        return "{" + ", ".join(f"{_format(k)}: {_format(v)}" for k, v in value.items()) + "}"
    if isinstance(value, list):
        return "[" + ", ".join(_format(v) for v in value) + "]"
    if isinstance(value, tuple):
        inner = ", ".join(_format(v) for v in value)
        return f"({inner},)" if len(value) == 1 else f"({inner})"
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError(f"policy_kwargs cannot hold the non-finite number {value}")
    if value is None or isinstance(value, bool | int | float | str):
        return repr(value)
    raise ValueError(
        f"policy_kwargs cannot hold {value!r} ({type(value).__name__}): only literals, dicts, "
        f"lists, tuples, activations and optimizers"
    )


def format_policy_kwargs(kwargs: Mapping[str, Any]) -> str:
    """``kwargs`` in RL Zoo's string form, ``"dict(net_arch=[64], activation_fn=nn.Tanh)"``:
    the inverse of :func:`parse_policy_kwargs` (``parse_policy_kwargs(format_policy_kwargs(kw))
    == kw``).

    Raises:
        ValueError: for a value :func:`parse_policy_kwargs` would not accept (another class,
            a function, an object, a non-finite number).
    """
    text = _format(dict(kwargs))
    parse_policy_kwargs(text)  # the round trip is part of the contract
    return text


# ------------------------------------------------------------------ algorithm kwargs
def _schedule(value: Any) -> Any:
    """RL Zoo's ``"lin_<v0>"`` (linear decay from v0 to 0 over the run: RL Zoo's
    ``linear_schedule``, ``progress_remaining * v0``) or a number. SB3's ``LinearSchedule``
    computes ``v0 + (1 - progress_remaining) (0 - v0)``, which differs in the last bits: the
    runs trained with ``lin_`` would not be reproduced."""
    if not isinstance(value, str):
        return value
    if value.startswith("lin_"):
        v0 = float(value[4:])
        return lambda progress_remaining: progress_remaining * v0
    return float(value)


def algo_kwargs(hp: dict[str, Any], n_actions: int, seed: int) -> dict[str, Any]:
    """The algorithm's keyword arguments of a :func:`load_hyperparams` entry.

    ``policy_kwargs`` strings are parsed (:func:`parse_policy_kwargs`), ``noise_type:
    normal`` with ``noise_std`` (default 0.1, action units) becomes a
    ``NormalActionNoise`` on ``n_actions`` entries, ``learning_rate`` / ``clip_range``
    strings become schedules, ``replay_buffer_class`` names one of
    :data:`REPLAY_BUFFERS` and its ``replay_buffer_kwargs`` string is
    parsed like ``policy_kwargs``, and ``seed`` is set.

    Raises:
        ValueError: for a ``noise_type`` other than ``normal``, another replay buffer, or
            bad ``policy_kwargs`` / ``replay_buffer_kwargs``.
    """
    kw = {k: v for k, v in hp.items() if k not in _NOT_ALGO_KWARGS}
    for key in ("policy_kwargs", "replay_buffer_kwargs"):
        if isinstance(kw.get(key), str):
            kw[key] = parse_policy_kwargs(kw[key])
    if "replay_buffer_class" in kw:
        kw["replay_buffer_class"] = _replay_buffer(kw["replay_buffer_class"])
    if hp.get("noise_type"):
        import numpy as np
        from stable_baselines3.common.noise import NormalActionNoise

        if hp["noise_type"] != "normal":
            raise ValueError(f"noise_type {hp['noise_type']!r} is not supported (use 'normal')")
        sigma = float(hp.get("noise_std", 0.1))
        kw["action_noise"] = NormalActionNoise(np.zeros(n_actions), sigma * np.ones(n_actions))
    for key in ("learning_rate", "clip_range"):
        if key in kw:
            kw[key] = _schedule(kw[key])
    kw["seed"] = int(seed)
    return kw


def _replay_buffer(name: Any) -> type:
    """The SB3 replay buffer class a YAML file names (one of :data:`REPLAY_BUFFERS`)."""
    if name not in REPLAY_BUFFERS:
        raise ValueError(f"replay_buffer_class must be one of {REPLAY_BUFFERS}, got {name!r}")
    if name == "HerReplayBuffer":
        import stable_baselines3

        return stable_baselines3.HerReplayBuffer
    from baselines.rl.replay import RewardInfoHerReplayBuffer

    return RewardInfoHerReplayBuffer


def env_wrappers(hp: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """The action transforms a YAML entry's ``env_wrapper`` (RL Zoo format) lists:
    dotted name (:data:`~baselines.rl.defaults.LIBRARY_BOX` or
    :data:`~baselines.rl.defaults.RESIDUAL_LWR`; an earlier name is read as today's,
    :data:`~baselines.rl.defaults.WRAPPER_ALIASES`) -> its keyword arguments.

    Raises:
        ValueError: if ``env_wrapper`` lists another wrapper (training applies only these).
    """
    wrappers = hp.get("env_wrapper") or []
    if isinstance(wrappers, str | dict):
        wrappers = [wrappers]
    found: dict[str, dict[str, Any]] = {}
    for w in wrappers:
        name = w if isinstance(w, str) else next(iter(w))
        kwargs = {} if isinstance(w, str) else dict(w[name] or {})
        name = WRAPPER_ALIASES.get(name, name)
        if name not in (LIBRARY_BOX, RESIDUAL_LWR):
            raise ValueError(
                f"env_wrapper {name!r} is not supported; the only ones are {LIBRARY_BOX} "
                f"and {RESIDUAL_LWR}"
            )
        found[name] = kwargs
    return found
