"""Files from others run no code: crafted agent zips, weights files and YAML files, each with
a payload that would leave a marker file, are refused by default and leave no marker."""

import base64
import importlib.util
import json
import pickle
import re
import shutil
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from baselines.rl import agent as rl_agent
from baselines.rl import hostile_agents, hyperparams

ROOT = Path(__file__).resolve().parents[2]


class _Payload:
    """Unpickling this opens (creates) the file ``marker``: code running from a file."""

    def __init__(self, marker: Path) -> None:
        self.marker = str(marker)

    def __reduce__(self):
        return (open, (self.marker, "w"))


def _crafted_zip(path: Path, marker: Path) -> Path:
    """An SB3-looking zip whose ``data`` entry carries a pickled payload, as SB3 stores its
    cloudpickled objects (base64 under ``:serialized:``)."""
    payload = base64.b64encode(pickle.dumps(_Payload(marker))).decode()
    data = {
        "policy_class": {":type:": "<class 'abc.ABCMeta'>", ":serialized:": payload},
        "num_timesteps": 100,
    }
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("data", json.dumps(data))
        z.writestr("_stable_baselines3_version", "2.9.2")
    return path


def _script(name: str):
    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_a_crafted_agent_zip_runs_no_code_unless_trusted(tmp_path, capsys):
    marker = tmp_path / "marker"
    crafted = _crafted_zip(tmp_path / "agent.zip", marker)
    codec = rl_agent.load().codec
    for kwargs in ({}, {"codec": codec}, {"codec": codec, "algo": "ppo"}):
        with pytest.raises(rl_agent.UntrustedAgentError, match="runs code from the file"):
            rl_agent.load(crafted, **kwargs)
    # the same refusal through the comparison's command line, with a clear message
    argv = ["--agent", str(crafted), "--out", str(tmp_path / "cmp"), "--n-goals", "2"]
    assert _script("compare_policies").main(argv) == 2
    assert "--trust-agent" in capsys.readouterr().err
    assert not marker.exists()
    # the payload is live: trusting the file runs it (SB3 then fails on the rest)
    with pytest.raises(Exception):  # noqa: B017 - whatever SB3 makes of the crafted file
        rl_agent.load(crafted, codec=codec, algo="ppo", trusted=True)
    assert marker.exists()


def test_a_crafted_weights_file_is_refused_without_running_it(tmp_path):
    import torch

    marker = tmp_path / "marker"
    shipped = rl_agent.shipped_agent_path()
    record = json.loads(shipped.with_suffix(".json").read_text())
    record.pop("weights")  # no SHA-256 to check: the loader itself must refuse the file
    (tmp_path / "agent.json").write_text(json.dumps(record))
    torch.save({"x": _Payload(marker)}, tmp_path / "agent.pt")
    with pytest.raises(ValueError, match="not a weights file"):
        rl_agent.load(tmp_path / "agent.pt")
    assert not marker.exists()
    # tensors that do not fit the recorded network, and weights that are not the recorded ones
    torch.save({"x": torch.zeros(3)}, tmp_path / "agent.pt")
    with pytest.raises(ValueError, match="do not fit"):
        rl_agent.load(tmp_path / "agent.pt")
    shutil.copy(shipped, tmp_path / "agent.pt")
    assert rl_agent.load(tmp_path / "agent.pt").codec.size == 156
    record["weights"] = {"agent.pt": {"sha256": "0" * 64, "timesteps": 1}}
    (tmp_path / "agent.json").write_text(json.dumps(record))
    with pytest.raises(ValueError, match="SHA-256"):
        rl_agent.load(tmp_path / "agent.pt")
    # a network far larger than the weights (a memory bomb) is not built
    record.pop("weights")
    kwargs = record["policy"]["kwargs"]
    record["policy"]["kwargs"] = kwargs.replace("pi=[256, 256]", "pi=[1000000, 1000000]")
    (tmp_path / "agent.json").write_text(json.dumps(record))
    with pytest.raises(ValueError, match="not building it"):
        rl_agent.load(tmp_path / "agent.pt")
    record["policy"]["kwargs"] = kwargs
    # a policy class outside the whitelist is refused before anything is built
    record["policy"]["class"] = "stable_baselines3.common.policies.ActorCriticPolicy"
    (tmp_path / "agent.json").write_text(json.dumps(record))
    with pytest.raises(ValueError, match="policy class"):
        rl_agent.load(tmp_path / "agent.pt")


def test_a_record_naming_another_env_module_imports_nothing(tmp_path, monkeypatch):
    """Gymnasium imports the module before a colon of an env id: a record is data, so an
    ``env_id`` other than the project's registered envs is refused when it is read."""
    import gymnasium as gym

    marker = tmp_path / "marker"
    (tmp_path / "pwn.py").write_text(f"open({str(marker)!r}, 'w').close()\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    shipped = rl_agent.shipped_agent_path()
    record = json.loads(shipped.with_suffix(".json").read_text())
    record["env_id"] = "pwn:Evil-v0"
    (tmp_path / "agent.json").write_text(json.dumps(record))
    shutil.copy(shipped, tmp_path / "agent.pt")
    with pytest.raises(ValueError, match="env_id must be one of the registered envs"):
        rl_agent.load(tmp_path / "agent.pt")
    with pytest.raises(ValueError, match=r"agent\.json"):
        rl_agent.read_record(tmp_path / "agent.json")
    # an agent made in code with such metadata does not make the env either
    agent = rl_agent.load(shipped)
    agent.metadata["env_id"] = "pwn:Evil-v0"
    with pytest.raises(ValueError, match="registered envs"):
        agent.make_env()
    assert not marker.exists()
    # the payload is live: Gymnasium itself imports the module (and then finds no env)
    with pytest.raises(gym.error.Error):
        gym.make("pwn:Evil-v0")
    assert marker.exists()


def test_the_shipped_agents_load_without_unpickling_anything(monkeypatch):
    """The safe format never calls pickle's full unpickler (torch's weights-only loader has
    its own restricted one)."""

    def refuse(*args, **kwargs):
        raise AssertionError("an unrestricted unpickler was called")

    # The residual agent runs LWR, whose compiled kernels numba reads from its own on-disk
    # cache (this machine's, with pickle) the first time in a process: warm it first.
    for path in rl_agent.shipped_agent_paths():
        rl_agent.load(path).predict(np.array([[3.0, 1.0]], dtype=np.float32))
    monkeypatch.setattr(pickle, "loads", refuse)
    monkeypatch.setattr(pickle, "load", refuse)
    import cloudpickle

    monkeypatch.setattr(cloudpickle, "loads", refuse)
    for path in rl_agent.shipped_agent_paths():
        agent = rl_agent.load(path)
        actions, _ = agent.predict(np.array([[3.0, 1.0]], dtype=np.float32))
        assert np.isfinite(actions).all()


def test_a_crafted_yaml_file_runs_no_code(tmp_path):
    import yaml

    marker = tmp_path / "marker"
    text = f'BasketThrow-v0:\n  n_envs: !!python/object/apply:builtins.open ["{marker}", "w"]\n'
    (tmp_path / "evil.yml").write_text(text)
    with pytest.raises(ValueError, match="plain YAML"):
        hyperparams.load_hyperparams("ppo", tmp_path / "evil.yml")
    assert not marker.exists()
    yaml.unsafe_load(text)  # the payload is live: an unsafe loader runs it
    assert marker.exists()

    marker.unlink()
    (tmp_path / "kwargs.yml").write_text(
        f"BasketThrow-v0:\n  policy_kwargs: \"dict(a=open('{marker}', 'w'))\"\n"
    )
    hp = hyperparams.load_hyperparams("ppo", tmp_path / "kwargs.yml")
    with pytest.raises(ValueError, match="policy_kwargs"):
        hyperparams.algo_kwargs(hp, 156, seed=0)
    assert not marker.exists()


def test_optimizers_are_named_from_a_whitelist_and_policy_kwargs_round_trip():
    import torch

    parse = hyperparams.parse_policy_kwargs
    kwargs = parse("dict(optimizer_class=th.optim.AdamW, optimizer_kwargs=dict(eps=1e-5))")
    assert kwargs == {"optimizer_class": torch.optim.AdamW, "optimizer_kwargs": {"eps": 1e-5}}
    assert parse("dict(o=torch.optim.SGD, p=optim.RMSprop)") == {
        "o": torch.optim.SGD,
        "p": torch.optim.RMSprop,
    }
    for bad in ("dict(o=th.optim.LBFGS)", "dict(o=th.optim.Optimizer)", "dict(o=os.system)"):
        with pytest.raises(ValueError, match="not allowed"):
            parse(bad)
    full = {
        "net_arch": {"pi": [256, 256], "vf": [64]},
        "activation_fn": torch.nn.Tanh,
        "optimizer_class": torch.optim.Adam,
        "ortho_init": True,
        "log_std_init": -2.0,
        "x": (1,),
        "y": {1: None},
    }
    text = hyperparams.format_policy_kwargs(full)
    assert "activation_fn=nn.Tanh" in text and "optimizer_class=th.optim.Adam" in text
    assert parse(text) == full
    for bad in ({"f": torch.nn.Module}, {"f": lambda: 0}, {"f": float("nan")}):
        with pytest.raises(ValueError, match="policy_kwargs"):
            hyperparams.format_policy_kwargs(bad)


_BOMB_AGENTS = {"20000 critics": "sac_her_basket_throw.pt"}


@pytest.mark.parametrize("name", sorted(hostile_agents.BOMBS))
def test_every_resource_bomb_is_refused_at_once(tmp_path, name):
    shipped = ROOT / "baselines" / "agents" / _BOMB_AGENTS.get(name, "ppo_basket_throw.pt")
    path = hostile_agents.BOMBS[name](tmp_path / "bomb", shipped)
    started = time.perf_counter()
    with pytest.raises(ValueError, match=re.escape(str(path.parent))):
        if path.suffix == ".yml":
            hyperparams.load_hyperparams("ppo", path)
        else:
            rl_agent.load(path)
    assert time.perf_counter() - started < 1.0


def test_every_field_that_sizes_a_network_counts(tmp_path):
    sac = ROOT / "baselines" / "agents" / "sac_her_basket_throw.pt"
    # 60 critics are within the bound, but far more than the weights store
    path = hostile_agents.critics_record(tmp_path / "many", sac, n_critics=60)
    with pytest.raises(ValueError, match="not building it"):
        rl_agent.load(path)
    path = hostile_agents.with_record(
        tmp_path / "deep",
        sac,
        lambda r: r["policy"].update(kwargs=f"dict(net_arch={[8] * 65})"),
    )
    with pytest.raises(ValueError, match="net_arch"):
        rl_agent.load(path)
    # the weights' real storage counts, not their declared entries
    import torch

    from baselines.rl.weights import network_size, stored_parameters

    base = torch.zeros(10)
    assert stored_parameters({"a": base, "b": base[:5]}) == 10
    assert network_size("sac", {"net_arch": [4], "n_critics": 3}, 2, 1) == (
        (2 * 4 + 4 + 4 * 1 + 1) + 2 * 3 * (3 * 4 + 4 + 4 * 1 + 1)
    )
    assert network_size("ppo", {"net_arch": dict(pi=[4], vf=[2])}, 2, 1) == 17 + 9


def test_a_bad_evaluations_file_is_named(tmp_path):
    from baselines.rl.curves import read_evaluations

    path = tmp_path / "evaluations.npz"
    np.savez(path, timesteps=np.arange(2), results=np.array([[1.0], [2.0]], dtype=object))
    with pytest.raises(ValueError, match=re.escape(f"{path}: not an evaluations file")):
        read_evaluations(path)
    np.savez(path, timesteps=np.arange(3), results=np.zeros((2, 4)), ep_lengths=np.ones((2, 4)))
    with pytest.raises(ValueError, match="rows"):
        read_evaluations(path)
    np.savez(path, timesteps=np.arange(2), results=np.zeros((2, 4)), ep_lengths=np.ones((2, 4)))
    assert read_evaluations(path)["results"].shape == (2, 4)


def test_yaml_anchors_within_the_bound_are_read(tmp_path):
    path = tmp_path / "anchors.yml"
    path.write_text(
        "defaults: &d {n_envs: 4, policy: MlpPolicy}\nBasketThrow-v0:\n  <<: *d\n  gamma: 0.9\n"
    )
    assert hyperparams.load_hyperparams("ppo", path) == {
        "n_envs": 4,
        "policy": "MlpPolicy",
        "gamma": 0.9,
    }
    path.write_text("a: &a [*a]\n")  # a recursive alias: PyYAML's composer refuses it
    with pytest.raises(ValueError, match=re.escape(str(path))):
        hyperparams.load_hyperparams("ppo", path)
