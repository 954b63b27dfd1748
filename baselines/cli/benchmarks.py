"""The measurements of ``basket-throw benchmark`` (:mod:`baselines.cli.benchmark` says
what each one times): the synthesizer, the env against the physical limit, and PPO
training."""

from __future__ import annotations

import os
import platform
import time
from collections.abc import Callable
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import scipy

from synthesis.engine import compiled_kernels
from synthesis.lwr import LWRSynthesizer
from synthesis.reference import brute_force_lwr
from throw_env.demos import make_library
from throw_env.task import PAPER_AREA

if TYPE_CHECKING:
    from baselines.rl.config import TrainSetup


def machine() -> dict:
    """CPU model, core count and library versions."""
    model = platform.processor() or "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    engine = "numpy" if compiled_kernels() is None else f"numba {metadata.version('numba')}"
    return {
        "cpu": model,
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "batch_engine": engine,
    }


def best_of(fn: Callable[[], object], repeats: int) -> float:
    """Fastest wall time (s) of ``repeats`` calls (the least disturbed by other load)."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def synthesis_benchmark(repeats: int = 5) -> dict:
    """Timings of the synthesizer (s), see :mod:`baselines.cli.benchmark`."""
    results: dict[str, float] = {}
    goals = PAPER_AREA.test_grid()
    rng = np.random.default_rng(0)
    singles = PAPER_AREA.sample(rng, 500)
    for grid in (0.5, 0.25):
        library = make_library(grid=grid)
        k = library.n_examples
        results[f"fit_{k}_s"] = best_of(lambda lib=library: LWRSynthesizer().fit(lib), 3)
        for local in ("constant", "linear"):
            lwr = LWRSynthesizer(local).fit(library)
            lwr.synthesize(singles[0])
            per_call = best_of(lambda s=lwr: [s.synthesize(q) for q in singles], repeats)
            results[f"synthesize_{local}_{k}_us"] = per_call / len(singles) * 1e6
            lwr.synthesize_batch(goals[:1])  # compile the kernels (or load them from the cache)
            results[f"batch_{local}_{k}_13041_ms"] = (
                best_of(lambda s=lwr: s.synthesize_batch(goals), repeats) * 1e3
            )
            results[f"batch_{local}_{k}_13041_numpy_engine_ms"] = (
                best_of(lambda s=lwr: s.synthesize_batch(goals, engine="numpy"), repeats) * 1e3
            )
        plain = LWRSynthesizer(velocities=False).fit(library)
        brute = best_of(
            lambda s=plain, lib=library: [
                brute_force_lwr(lib, s.knots, s.weights(q)) for q in singles[:20]
            ],
            1,
        )
        results[f"brute_force_{k}_us"] = brute / 20 * 1e6
        single_plain = best_of(lambda s=plain: [s.synthesize(q) for q in singles], repeats)
        results[f"brute_force_ratio_{k}"] = brute / 20 / (single_plain / len(singles))
    return results


def interleaved_best(runs: dict[str, Callable[[], object]], repeats: int) -> dict[str, float]:
    """Fastest wall time (s) of each function over ``repeats`` rounds that call them in
    turn, so that a change of the machine's load affects them alike."""
    times: dict[str, list[float]] = {name: [] for name in runs}
    for _ in range(repeats):
        for name, fn in runs.items():
            start = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - start)
    return {name: min(t) for name, t in times.items()}


def _bare_loop(model: object, starts: np.ndarray, n_steps: np.ndarray) -> Callable[[], None]:
    """``mj_step`` in C (one simulation, one thread) from each start posture (rad) at rest for
    its number of steps, controls zero: the physical limit."""
    import mujoco.batch

    sims = mujoco.batch.Batch(model, 1, nthread=1)
    ids = np.zeros(1, dtype=np.int32)

    def run() -> None:
        for q0, n in zip(starts, n_steps, strict=True):
            sims.reset(stage=0)
            sims.qpos[0, : len(q0)] = q0
            sims.step(ids=ids, nstep=int(n))

    return run


def _feedforward_costs(executor: object, movements: list, repeats: int) -> dict:
    """Microseconds per reference point of the two feed-forward evaluations, and their
    largest difference (N m)."""
    import mujoco
    import mujoco.batch

    from throw_env.dynamics import InverseDynamics

    t = [np.linspace(0.0, m.release_time, 184) for m in movements]
    q = np.concatenate([m.position(x) for m, x in zip(movements, t, strict=True)])
    qd = np.concatenate([m.velocity(x) for m, x in zip(movements, t, strict=True)])
    qdd = np.concatenate([m.acceleration(x) for m, x in zip(movements, t, strict=True)])
    n, model = len(q), executor.model
    out = {}
    for name, compiled in (("compiled", True), ("python", False)):
        try:
            inverse = InverseDynamics(model, compiled=compiled)
        except ImportError:
            continue
        reference = inverse(q, qd, qdd)
        out[f"ff_mj_inverse_{name}_us_per_point"] = (
            best_of(lambda f=inverse: f(q, qd, qdd), repeats) / n * 1e6
        )
    sims = mujoco.batch.Batch(model, n, nthread=1)
    mass, bias, passive = sims.bind("M"), sims.bind("qfrc_bias"), sims.bind("qfrc_passive")
    rows = np.repeat(np.arange(model.nv), model.M_rownnz)
    cols = model.M_colind

    def forward() -> np.ndarray:
        sims.qpos[:], sims.qvel[:] = q, qd
        sims.forward(stage=mujoco.mjtStage.mjSTAGE_VEL)
        full = np.zeros((n, model.nv, model.nv))
        full[:, rows, cols] = mass
        full[:, cols, rows] = mass
        return np.einsum("pij,pj->pi", full, qdd) + bias - passive

    out["ff_batched_forward_us_per_point"] = best_of(forward, repeats) / n * 1e6
    out["ff_batched_forward_minus_mj_inverse_max_nm"] = float(np.abs(forward() - reference).max())
    return out


_COLD_START = """
import time
start = time.perf_counter()
import gymnasium, throw_env
imported = time.perf_counter()
env = gymnasium.make("BasketThrow-v0")
env.reset(seed=0)
env.step(env.action_space.sample())
print(imported - start, time.perf_counter() - imported)
"""


def cold_start(runs: int = 5) -> dict[str, float]:
    """Seconds of ``import gymnasium, throw_env`` and of the first ``gym.make`` + ``reset``
    + ``step`` after it, each in a fresh process (``runs`` of them, the fastest and the
    median kept); the compiled kernels come from numba's cache, warm by then (the caller
    has stepped them in this process)."""
    import subprocess
    import sys

    imports, firsts = [], []
    for _ in range(runs):
        out = subprocess.run(
            [sys.executable, "-c", _COLD_START], check=True, capture_output=True, text=True
        )
        seconds = [float(x) for x in out.stdout.split()]
        imports.append(seconds[0])
        firsts.append(seconds[1])
    return {
        "cold_import_throw_env_s": min(imports),
        "cold_import_throw_env_median_s": float(np.median(imports)),
        "cold_first_step_s": min(firsts),
        "cold_first_step_median_s": float(np.median(firsts)),
    }


def env_benchmark(n_throws: int = 300, repeats: int = 3, num_envs: int = 64) -> dict:
    """The limit, the env, the executor, the vector env and the grid; see
    :mod:`baselines.cli.benchmark`."""
    import gymnasium as gym

    import throw_env  # noqa: F401  (registers the env)
    from throw_env.batch import evaluate_movements
    from throw_env.executor import BatchExecutor, available_cores

    cores = available_cores()
    results: dict[str, float] = {"load_average_before": os.getloadavg()[0], "cores": cores}
    library = make_library(grid=0.5, space="joint")
    lwr = LWRSynthesizer().fit(library)
    goals = PAPER_AREA.sample(np.random.default_rng(0), n_throws)
    batch = lwr.synthesize_batch(goals)
    movements = [batch.movement(i) for i in range(n_throws)]
    env = gym.make("BasketThrow-v0").unwrapped
    actions, _ = env.codec.encode_batch(batch, clip=True)

    executor = BatchExecutor(n_threads=1)
    n_steps = executor.execute(movements).n_steps  # compiles (or loads) the loop first
    starts = np.array([m.position(0.0) for m in movements])

    def run_env() -> None:
        for goal, action in zip(goals, actions, strict=True):
            env.reset(options={"basket": goal})
            env.step(action)

    run_env()
    best = interleaved_best(
        {
            "limit": _bare_loop(executor.controller.held_model, starts, n_steps),
            "arm": _bare_loop(executor.model, starts, n_steps),
            "executor": lambda: executor.execute(movements),
            "env": run_env,
        },
        repeats,
    )
    limit_s = best["limit"]
    results.update(
        {
            "steps_per_throw": float(n_steps.mean()),
            "limit_ms_per_throw": limit_s / n_throws * 1e3,
            "limit_us_per_step": limit_s / n_steps.sum() * 1e6,
            "arm_alone_limit_ms_per_throw": best["arm"] / n_throws * 1e3,
            "env_ms_per_throw_one_core": best["env"] / n_throws * 1e3,
            "env_throws_per_s_one_core": n_throws / best["env"],
            "env_over_limit": best["env"] / limit_s,
            "executor_ms_per_throw_one_thread": best["executor"] / n_throws * 1e3,
            "executor_over_limit": best["executor"] / limit_s,
            "executor_over_arm_alone_limit": best["executor"] / best["arm"],
        }
    )
    results.update(_feedforward_costs(executor, movements[:32], repeats))
    executor.close()

    for size in sorted({16, num_envs}):
        vec = gym.make_vec("BasketThrow-v0", num_envs=size)
        vec.reset(seed=0)
        rounds = max(1, n_throws // size)
        stacked = [np.resize(actions, (size, actions.shape[1])) for _ in range(rounds)]

        def run_vector(v: object = vec, batches: list = stacked) -> None:
            for a in batches:
                v.step(a)

        run_vector()
        throws = rounds * size
        results[f"vector_env_{size}_throws_per_s_all_cores"] = throws / best_of(run_vector, repeats)
        vec.close()

    grid = PAPER_AREA.test_grid()
    full = lwr.synthesize_batch(grid)
    start = time.perf_counter()
    evaluate_movements(
        grid, full.coefficients, full.durations, full.release_phases, full.knots, n_threads=cores
    )
    results[f"physics_{len(grid)}_throws_s"] = time.perf_counter() - start
    results.update(cold_start())
    results["load_average_after"] = os.getloadavg()[0]
    return results


ROLLOUT_THROWS = 2048
"""Throws per PPO rollout in every ``--train`` configuration (the packaged 2 x 1024)."""


def _learn_speed(cfg: TrainSetup, throws: int, out: Path) -> dict[str, float]:
    """Seconds of one PPO ``learn(throws)`` on a fresh model of ``cfg`` and a fresh env of
    its ``vec_env`` and ``env_threads`` (TensorBoard logs under ``out``, no evaluation or
    checkpoints), and the seconds spent collecting rollouts."""
    import torch
    from stable_baselines3.common.callbacks import BaseCallback

    from baselines.rl.train import build_envs, create_model

    env, eval_env = build_envs(cfg, out / "monitor", 0)
    eval_env.close()
    model = create_model(cfg, env, out, verbose=0)
    torch.set_num_threads(cfg.config.torch_threads)
    rollouts: list[float] = []

    class Rollouts(BaseCallback):
        def _on_rollout_start(self) -> None:
            self.t0 = time.perf_counter()

        def _on_rollout_end(self) -> None:
            rollouts.append(time.perf_counter() - self.t0)

        def _on_step(self) -> bool:
            return True

    start = time.perf_counter()
    model.learn(throws, callback=Rollouts(), progress_bar=False)
    learn_s = time.perf_counter() - start
    env.close()
    return {"learn_s": learn_s, "rollout_s": sum(rollouts), "throws": model.num_timesteps}


def _setup_time(out: Path) -> float:
    """``setup_s`` (s) of ``basket-throw train --interior-knots 16``: from its start to
    ``learn()``, as its run record holds it (one rollout is trained after it)."""
    import json
    import subprocess
    import sys

    cmd = [sys.executable, "-m", "baselines", "train", "--interior-knots"]
    cmd += ["16", "--timesteps", "1", "--eval-freq", "1000000", "--checkpoint-freq", "1000000"]
    subprocess.run([*cmd, "--no-progress", "--out", str(out)], check=True, capture_output=True)
    return float(json.loads((out / "train_meta.json").read_text())["segments"][0]["setup_s"])


def train_benchmark(throws: int = 8192, repeats: int = 1) -> dict:
    """PPO ``learn()`` throws/s on the 16-knot action (packaged ``ppo.yml``, LibraryBox,
    one torch thread) on the native vector env (on the training default's threads, and on
    every core or one thread) and on ``SubprocVecEnv``, with the YAML's n_envs = 2 (n_steps
    1024), and on the vector env with 16 and 64 sub-envs (n_steps 128 and 32: the same 2048
    throws per rollout, batches and epochs); the configurations run in turn, ``repeats``
    rounds, fastest kept. Also the set-up time of ``basket-throw train``."""
    import tempfile

    from baselines.rl.config import TrainConfig, coarse_knots, resolve_config
    from throw_env.executor import available_cores

    knots = coarse_knots(16)
    configs = {  # name: (n_envs, vec_env, env_threads (None: the training default))
        "vector_2": (2, "vector", None),
        "vector_2_all_cores": (2, "vector", available_cores()),
        "subproc_2": (2, "subproc", None),
        "vector_16": (16, "vector", None),
        "vector_16_one_thread": (16, "vector", 1),
        "vector_64": (64, "vector", None),
    }
    results: dict[str, float] = {"load_average_before": os.getloadavg()[0], "throws": throws}
    best: dict[str, dict[str, float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(repeats):
            for name, (n_envs, vec_env, threads) in configs.items():
                steps = {"n_steps": ROLLOUT_THROWS // n_envs}
                config = TrainConfig(
                    "ppo",
                    throws,
                    0,
                    n_envs=n_envs,
                    knots=knots,
                    overrides=steps,
                    vec_env=vec_env,
                    env_threads=threads,
                )
                run = _learn_speed(resolve_config(config), throws, Path(tmp) / f"{name}_{r}")
                if name not in best or run["learn_s"] < best[name]["learn_s"]:
                    best[name] = run
        results["setup_s_train_rl_k16"] = _setup_time(Path(tmp) / "setup")
    speed = {name: run["throws"] / run["learn_s"] for name, run in best.items()}
    for name, run in best.items():
        results[f"ppo_k16_{name}_learn_throws_per_s"] = speed[name]
        results[f"ppo_k16_{name}_rollout_fraction"] = run["rollout_s"] / run["learn_s"]
    for name in ("vector_2", "vector_16", "vector_64"):
        results[f"{name}_over_subproc_2"] = speed[name] / speed["subproc_2"]
    results["load_average_after"] = os.getloadavg()[0]
    return results
