"""The fuzz cases of agent and training files: the resource bombs of
:data:`baselines.rl.hostile_agents.BOMBS` (each must be refused), mutated ``evaluations.npz``
archives, YAML alias nests given as ``--hyperparams`` and goal sets of random anisotropy
(``synthesis.goals.goal_span``); a ``ValueError`` is the only accepted refusal."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from baselines.cli.fuzzing import Tally, mutate
from baselines.rl import agent as rl_agent
from baselines.rl.curves import read_evaluations
from baselines.rl.hostile_agents import BOMBS
from baselines.rl.hyperparams import load_hyperparams
from synthesis.goals import goal_span

__all__ = ["fuzz_agent_files"]


def _accepted(_: object) -> None:
    """Any result of an accepted input is fine (only what is raised is judged)."""
    return None


def _alias_nest(rng: np.random.Generator) -> str:
    """A YAML ``BasketThrow-v0`` entry whose ``callback`` is a random nest of aliases."""
    fan, depth = int(rng.integers(1, 13)), int(rng.integers(1, 10))
    lines = ["l0: &l0 [" + ", ".join(["x"] * fan) + "]"]
    lines += [f"l{i}: &l{i} [" + ", ".join([f"*l{i - 1}"] * fan) + "]" for i in range(1, depth)]
    return "\n".join([*lines, f"BasketThrow-v0: {{callback: *l{depth - 1}}}", ""])


def fuzz_agent_files(rng: np.random.Generator, n: int, folder: Path) -> list[Tally]:
    """``n`` mutated evaluation archives, ``n // 10`` alias nests and goal sets, and every
    bomb once; files are written into ``folder``."""
    shipped = {p.stem: p for p in rl_agent.shipped_agent_paths()}
    bombs = Tally("hostile agent files (bombs)", (ValueError,))
    for name, maker in BOMBS.items():
        agent = shipped["sac_her_basket_throw" if "critics" in name else "ppo_basket_throw"]
        path = maker(folder / name.replace(" ", "_").replace("/", "_"), agent)
        load = (lambda p=path: load_hyperparams("ppo", p)) if path.suffix == ".yml" else (
            lambda p=path: rl_agent.load(p))  # fmt: skip
        bombs.run(name, load, _accepted, "must")
    buffer = io.BytesIO()
    np.savez(buffer, timesteps=np.arange(3), results=-np.ones((3, 8)),
             ep_lengths=np.ones((3, 8), int), successes=np.ones((3, 8), bool))  # fmt: skip
    evaluations = Tally("read_evaluations (mutated)", (ValueError,))
    archive = folder / "evaluations.npz"
    for i in range(n):
        archive.write_bytes(mutate(rng, buffer.getvalue()))
        evaluations.run(f"archive {i}", lambda: read_evaluations(archive), _accepted, "may")
    aliases = Tally("load_hyperparams (alias nests)", (ValueError,))
    yaml_file = folder / "nest.yml"
    spans = Tally("goal_span (random anisotropy)", (ValueError,))
    for i in range(max(1, n // 10)):
        yaml_file.write_text(_alias_nest(rng))
        aliases.run(f"nest {i}", lambda: load_hyperparams("ppo", yaml_file), _accepted, "may")
        goals = rng.standard_normal((int(rng.integers(3, 31)), 2)) * [
            1.0,
            10 ** rng.uniform(-14, 0),
        ]
        spans.run(f"goals {i}", lambda g=goals: goal_span(g), _accepted, "may")
    return [bombs, evaluations, aliases, spans]
