"""Agents load fast and light: what the loader, the training flags and the checks of
untrusted files import, and that the fast network acts as SB3's, bit for bit."""

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
HEAVY = ("numpy", "scipy", "mujoco", "gymnasium", "torch", "numba", "stable_baselines3")


def _imported(code: str) -> list[str]:
    """The :data:`HEAVY` modules a fresh interpreter holds after running ``code``."""
    probe = f"{code}\nimport sys\nprint([m for m in {HEAVY!r} if m in sys.modules])"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    result = subprocess.run(
        [sys.executable, "-c", probe], env=env, capture_output=True, text=True, check=True
    )
    return eval(result.stdout.strip().splitlines()[-1])  # a list of names we printed


def test_the_training_flags_import_nothing_heavy():
    """``basket-throw train --help`` builds its flags from TrainConfig: no numpy, SB3, torch."""
    code = "from baselines.cli import build_parser\nbuild_parser('train').format_help()"
    assert _imported(code) == []
    code = "from baselines.rl import config, hyperparams\nhyperparams.check_algo('SAC')"
    assert _imported(code) == []


import json  # noqa: E402
import shutil  # noqa: E402

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from baselines.rl import agent as rl_agent  # noqa: E402
from baselines.rl import (  # noqa: E402
    agent_save,
    hostile_agents,
    residual_map,
)
from throw_env.task import PAPER_AREA, goal_observation  # noqa: E402

AGENTS = ROOT / "baselines" / "agents"
SHIPPED = rl_agent.shipped_agent_paths()


def test_loading_and_acting_import_neither_sb3_mujoco_nor_numba():
    """The loader imports neither torch nor scipy; loading and acting with every shipped
    agent import torch (and scipy, for the residual agent's LWR) but no SB3, MuJoCo or
    numba, and build no example library."""
    assert _imported("import baselines.rl.agent") == ["numpy", "gymnasium"]
    code = (
        "import numpy as np\nimport throw_env.demos\nfrom baselines.rl import agent\n"
        "def refuse(*a, **k): raise AssertionError('an example library was built')\n"
        "throw_env.demos.make_library = refuse\n"
        "for p in agent.shipped_agent_paths():\n"
        "    agent.load(p).predict(np.array([[3.0, 1.0]], dtype=np.float32))"
    )
    assert sorted(_imported(code)) == ["gymnasium", "numpy", "scipy", "torch"]


def test_every_bomb_is_refused_before_torch_under_300_mb():
    from synthesis import hostile_files

    library = dict(hostile_agents.LIBRARY_BOMBS)  # the 1.6 GB bomb takes a minute to make:
    library["library deflate bomb (1.6 GB declared)"] = lambda folder: hostile_agents._library_file(
        folder,
        hostile_files.deflate_bomb("goals", 300 << 20),  # over the 256 MiB limit too
    )
    rows = hostile_agents.measure_refusals(library_bombs=library)
    assert [r["bomb"] for r in rows] == [*hostile_agents.BOMBS, *hostile_agents.LIBRARY_BOMBS]
    for row in rows:
        assert row["refused"], row
        assert row["seconds"] < 1.0 and row["rss_after_mb"] < 300 and not row["torch"], row


# ------------------------------------------------------------- the fast network
def _sb3_policy(algo, obs_space, act_space, kwargs):
    import torch

    from baselines.rl.hyperparams import algo_class

    torch.manual_seed(0)
    name = "MultiInputPolicy" if isinstance(obs_space, gym.spaces.Dict) else "MlpPolicy"
    policy = algo_class(algo).policy_aliases[name](obs_space, act_space, lambda _: 1e-3, **kwargs)
    policy.set_training_mode(False)
    return policy


_BOX = gym.spaces.Box(np.float32([1.0, 0.5]), np.float32([5.0, 1.5]), dtype=np.float32)
_GOALS = gym.spaces.Dict(
    {
        "observation": gym.spaces.Box(-1.0, 1.0, (1,), np.float64),
        "desired_goal": gym.spaces.Box(-5.0, 5.0, (3,), np.float64),
        "achieved_goal": gym.spaces.Box(-5.0, 5.0, (3,), np.float64),
    }
)
_NETWORKS = [
    ("ppo", _BOX, {}),
    ("ppo", _BOX, {"net_arch": {"pi": [32, 16], "vf": [8]}, "log_std_init": -1.0}),
    ("ppo", _GOALS, {"net_arch": [16], "activation_fn": "ReLU"}),
    ("sac", _GOALS, {"net_arch": [32, 32], "n_critics": 3}),
    ("sac", _BOX, {"net_arch": {"pi": [16], "qf": [8, 8]}, "activation_fn": "ELU"}),
    ("td3", _GOALS, {"net_arch": [32, 16]}),
    ("td3", _BOX, {"n_critics": 1}),  # SB3's default [400, 300]
]


@pytest.mark.parametrize(
    "algo, obs_space, kwargs", _NETWORKS, ids=[f"{n[0]}-{i}" for i, n in enumerate(_NETWORKS)]
)
def test_the_fast_network_is_sb3s_bit_for_bit(algo, obs_space, kwargs):
    """Same state_dict keys, order and shapes; same actions, deterministic and sampled for
    the same torch seed, for one observation and a batch."""
    import torch

    from baselines.rl import policy_net

    if "activation_fn" in kwargs:
        kwargs = {**kwargs, "activation_fn": getattr(torch.nn, kwargs["activation_fn"])}
    act_space = gym.spaces.Box(-1.0, 1.0, (9,), np.float32)
    assert policy_net.supported(algo, kwargs, obs_space, act_space)
    sb3 = _sb3_policy(algo, obs_space, act_space, kwargs)
    state = sb3.state_dict()
    fast = policy_net.build(algo, obs_space, act_space, kwargs, state)
    assert [(k, v.shape) for k, v in fast.state_dict().items()] == [
        (k, v.shape) for k, v in state.items()
    ]
    obs_space.seed(1)
    batch = [obs_space.sample() for _ in range(64)]
    if isinstance(obs_space, gym.spaces.Dict):
        batch = {k: np.stack([b[k] for b in batch]) for k in obs_space.spaces}
        one = {k: v[0] for k, v in batch.items()}
    else:
        batch, one = np.stack(batch), batch[0]
    for obs in (batch, one):
        for deterministic in (True, False):
            torch.manual_seed(3)
            want = sb3.predict(obs, deterministic=deterministic)[0]
            torch.manual_seed(3)
            got = fast.predict(obs, deterministic=deterministic)[0]
            assert got.dtype == want.dtype and got.shape == want.shape
            np.testing.assert_array_equal(got, want)
    # a wrong shape is refused as SB3 refuses it
    with pytest.raises(ValueError):
        fast.predict(
            np.zeros((3, 5)) if not isinstance(obs_space, gym.spaces.Dict) else batch["observation"]
        )


def test_what_only_sb3_builds_is_built_by_sb3():
    from baselines.rl import policy_net

    act = gym.spaces.Box(-1.0, 1.0, (4,), np.float32)
    assert not policy_net.supported("ppo", {"use_sde": True}, _BOX, act)
    assert not policy_net.supported("ppo", {"squash_output": True}, _BOX, act)
    assert not policy_net.supported("ppo", {"net_arch": [{"pi": [8]}]}, _BOX, act)  # legacy
    assert not policy_net.supported("sac", {"net_arch": {"pi": [8]}}, _BOX, act)  # no qf
    assert not policy_net.supported("sac", {}, gym.spaces.Box(0, 1, (2, 2)), act)


@pytest.mark.parametrize("path", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_shipped_agents_act_as_their_sb3_policies_bit_for_bit(path):
    """The shipped agents' fast networks give the actions of the SB3 policy built from the
    same record and weights (what load() built before), on 500 baskets."""
    from baselines.rl import policy_net, weights
    from baselines.rl.hyperparams import parse_policy_kwargs

    agent = rl_agent.load(path)
    assert isinstance(agent.model, policy_net.PolicyNet)
    spec = agent.metadata["policy"]
    sb3 = weights._sb3_policy(
        agent.metadata["algo"],
        spec["class"],
        agent.model.observation_space,
        agent.model.action_space,
        parse_policy_kwargs(spec["kwargs"]),
        agent.model.state_dict(),
        path,
    )
    baskets = np.random.default_rng(5).uniform([1.0, 0.5], [5.0, 1.5], (500, 2))
    obs = goal_observation(baskets) if agent.goal_conditioned else baskets.astype(np.float32)
    np.testing.assert_array_equal(
        agent.model.predict(obs, deterministic=True)[0], sb3.predict(obs, deterministic=True)[0]
    )


# ------------------------------------------------------------- the residual's base
RESIDUAL = AGENTS / "ppo_residual_basket_throw.pt"


@pytest.fixture(scope="module")
def residual_spec_and_codec():
    from baselines.rl.residual_spec import ResidualSpec

    record = rl_agent.read_record(RESIDUAL.with_suffix(".json"))
    from throw_env.codec import SplineActionCodec

    return ResidualSpec.from_dict(record["residual"]), SplineActionCodec.from_dict(record["codec"])


def test_the_numpy_lwr_is_the_compiled_kernel_bit_for_bit(residual_spec_and_codec):
    """FittedBase's numpy solve equals the numba engine's solutions (which numpy's own
    engine does not, to 1e-14) on 3000 baskets, edges and the examples' goals included."""
    pytest.importorskip("numba")
    from synthesis.bspline import basis_count

    spec, codec = residual_spec_and_codec
    base = residual_map.FittedBase.fit(spec, codec)
    s = base.synthesizer
    goals = np.concatenate(
        [PAPER_AREA.sample(np.random.default_rng(1), 3000), s.goals, [PAPER_AREA.low]]
    )
    coef, empty, ok = residual_map.lwr_constant(
        goals, s.goals, s.radii, s._gram_columns, s._rhs, basis_count(s.knots)
    )
    assert not empty.any() and ok.all()
    compiled = s.synthesize_batch(goals, engine="numba").coefficients.reshape(len(goals), -1)
    np.testing.assert_array_equal(coef, compiled)
    assert base.exact
    want = s.synthesize_batch(goals, engine="numba")
    np.testing.assert_array_equal(base.predict(goals)[0], codec.encode_batch(want, clip=True)[0])
    with pytest.raises(ValueError, match="hull"):
        base.predict(np.array([[9.0, 9.0]]))


def _assert_same_fit(got: np.ndarray, want: np.ndarray) -> None:
    """The same least-squares fit, up to the summation order of this machine's BLAS (the
    shipped file was written on another CPU: sums of ~300 terms differ by a few ulps, so
    entries agree to 1e-12 of the array's largest)."""
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * np.abs(want).max())


def test_the_shipped_residual_agent_reads_its_base_and_acts_as_before(residual_spec_and_codec):
    """Its stored base is the fit of its record's examples, array for array; loaded, it
    builds no library, and acts as the env's residual (SynthesisPolicy on the compiled
    engine) plus its policy, to one float32 rounding; its first action in a fresh process
    takes under 0.5 s."""
    import throw_env.demos
    from baselines.rl.residual_map import ResidualMap

    spec, codec = residual_spec_and_codec
    fresh = residual_map.FittedBase.fit(spec, codec).synthesizer
    entry = rl_agent.read_record(RESIDUAL.with_suffix(".json"))["residual_base"]
    stored = residual_map.FittedBase.read(
        AGENTS / entry["file"], spec, codec, entry["sha256"]
    ).synthesizer
    for name in ("goals", "radii", "_gram_columns", "_rhs", "_durations", "_release_phases"):
        _assert_same_fit(getattr(stored, name), getattr(fresh, name))

    def refuse(*args, **kwargs):
        raise AssertionError("load() must not build a library")

    with pytest.MonkeyPatch.context() as m:
        m.setattr(throw_env.demos, "make_library", refuse)
        agent = rl_agent.load(RESIDUAL)
    env = gym.make("BasketThrow-v0", knots=np.array(codec.knots))
    reference = ResidualMap(spec, env)  # what the agent was trained through
    baskets = PAPER_AREA.sample(np.random.default_rng(2), 300).astype(np.float32)
    raw = agent.model.predict(baskets, deterministic=True)[0]
    # float32 actions from bases equal to 1e-12: equal up to one float32 rounding (6e-8)
    np.testing.assert_allclose(
        agent.predict(baskets)[0], reference(baskets, raw), rtol=0, atol=1.2e-7
    )
    code = (
        "import time, numpy as np\nfrom baselines.rl import agent\n"
        f"a = agent.load({str(RESIDUAL)!r})\nt = time.perf_counter()\n"
        "a.predict(np.array([[3.0, 1.0]], dtype=np.float32))\n"
        "print(time.perf_counter() - t)"
    )
    env_vars = {**os.environ, "PYTHONPATH": str(ROOT)}
    out = subprocess.run(
        [sys.executable, "-c", code], env=env_vars, capture_output=True, text=True, check=True
    )
    assert float(out.stdout.strip().splitlines()[-1]) < 0.5


def _residual_copy(folder: Path) -> tuple[Path, dict]:
    folder.mkdir()
    for suffix in (".pt", ".json"):
        shutil.copy(RESIDUAL.with_suffix(suffix), folder / f"agent{suffix}")
    shutil.copy(AGENTS / "ppo_residual_basket_throw_base.npz", folder / "agent_base.npz")
    record = json.loads((folder / "agent.json").read_text())
    record.pop("weights")
    record["residual_base"]["file"] = "agent_base.npz"
    (folder / "agent.json").write_text(json.dumps(record))
    return folder / "agent.pt", record


def test_a_bad_residual_base_is_refused_naming_it(tmp_path):
    path, record = _residual_copy(tmp_path / "a")
    assert rl_agent.load(path).predict(np.array([3.0, 1.0], np.float32))[0].shape == (338,)
    for entry, match in (
        ({"file": "../agent_base.npz", "sha256": "0"}, "residual_base"),
        ({"file": "agent_base.npz"}, "residual_base"),
        ({**record["residual_base"], "sha256": "0" * 64}, "SHA-256"),
    ):
        (tmp_path / "a" / "agent.json").write_text(json.dumps({**record, "residual_base": entry}))
        with pytest.raises(ValueError, match=match):
            rl_agent.load(path)
    (tmp_path / "a" / "agent.json").write_text(
        json.dumps({**record, "residual_base": {"file": "agent_base.npz", "sha256": None}})
    )
    with pytest.raises(ValueError, match="residual_base"):
        rl_agent.load(path)
    # a file that is not the base of the agent's codec, or not a file
    import hashlib

    base = tmp_path / "a" / "agent_base.npz"
    arrays = dict(np.load(base))
    twin = arrays["goals"].copy()
    twin[1] = twin[0]
    for change, match in (
        ({"knots": arrays["knots"][:-1]}, "knots"),
        ({"rhs": arrays["rhs"][:, :, :3]}, "shapes"),
        ({"goals": twin}, "same goal"),
        ({"durations": arrays["durations"] * np.nan}, "NaN"),
        ({"band": arrays["band"].astype(np.float32)}, "float64"),
    ):
        np.savez(base, **{**arrays, **change})
        sha = hashlib.sha256(base.read_bytes()).hexdigest()
        entry = {"file": "agent_base.npz", "sha256": sha}
        (tmp_path / "a" / "agent.json").write_text(json.dumps({**record, "residual_base": entry}))
        with pytest.raises(ValueError, match=match) as info:
            rl_agent.load(path)
        assert str(base) in str(info.value)
    base.unlink()
    os.symlink("/dev/zero", base)
    with pytest.raises(ValueError, match="regular file"):
        rl_agent.load(path)


def test_store_fitted_base_writes_the_base_a_record_names(tmp_path):
    path, record = _residual_copy(tmp_path / "a")
    record.pop("residual_base")
    (tmp_path / "a" / "agent.json").write_text(json.dumps(record))
    (tmp_path / "a" / "agent_base.npz").unlink()
    fitted_on_load = rl_agent.load(path)  # no base file: fitted from the examples
    written = agent_save.store_fitted_base(path)
    assert written == tmp_path / "a" / "agent_base.npz"
    after = json.loads((tmp_path / "a" / "agent.json").read_text())
    assert {k: v for k, v in after.items() if k != "residual_base"} == record
    shipped = np.load(AGENTS / "ppo_residual_basket_throw_base.npz")
    for key, value in np.load(written).items():
        _assert_same_fit(value, shipped[key])
    baskets = PAPER_AREA.sample(np.random.default_rng(3), 50).astype(np.float32)
    np.testing.assert_array_equal(
        rl_agent.load(path).predict(baskets)[0], fitted_on_load.predict(baskets)[0]
    )
    with pytest.raises(ValueError, match="not a residual agent"):
        agent_save.store_fitted_base(SHIPPED[0])


# ------------------------------------------------------------- SAC / TD3 in SB3 alone
@pytest.mark.parametrize("name", ["sac_her_basket_throw", "td3_her_basket_throw"])
def test_sac_and_td3_zips_act_as_the_agents(name, tmp_path):
    """The zip declares the agent's box as its action space, so SB3's unscale_action maps
    the tanh output through it: the agent's env actions to float32 rounding (1 ulp of 1)."""
    import stable_baselines3

    from baselines.rl.sb3_export import export_sb3_zip, export_zoo_folder
    from throw_env.goal_env import goal_observation

    out = export_sb3_zip(AGENTS / f"{name}.pt", tmp_path / "agent.zip")
    agent = rl_agent.load(AGENTS / f"{name}.pt")
    model = getattr(stable_baselines3, name[:3].upper()).load(out, device="cpu")
    np.testing.assert_array_equal(model.action_space.low, np.float32(agent.box.low))
    np.testing.assert_array_equal(model.action_space.high, np.float32(agent.box.high))
    baskets = np.random.default_rng(0).uniform([1.0, 0.5], [5.0, 1.5], (1000, 2))
    want = agent.predict(baskets)[0]
    got = model.predict(goal_observation(baskets), deterministic=True)[0]
    assert got.dtype == np.float32
    np.testing.assert_allclose(got, want, rtol=0, atol=np.finfo(np.float32).eps)
    # the weights alone act in the box's coordinates: far from the agent's actions
    assert (
        np.abs(agent.model.predict(goal_observation(baskets), deterministic=True)[0] - want).max()
        > 0.1
    )
    with pytest.raises(ValueError, match="only PPO agents make an RL Zoo folder"):
        export_zoo_folder(AGENTS / f"{name}.pt", tmp_path / "zoo")
