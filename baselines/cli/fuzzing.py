"""The tries of ``basket-throw fuzz`` (:mod:`baselines.cli.fuzz` says what is tried and
what counts as a failure): hostile library files, env steps and resets, synthesizers at
hostile goals, fits of random libraries, each counted by a :class:`Tally`."""

from __future__ import annotations

import zipfile
from collections import Counter
from collections.abc import Callable
from pathlib import Path

import numpy as np
from scipy.interpolate import BSpline
from scipy.spatial import ConvexHull

from baselines.interpolation import CoefficientInterpolator, NearestExample
from synthesis import LibraryFormatError, LWRSynthesizer, MovementLibrary, TimingModel
from synthesis.hostile_files import (
    archive,
    deflate_bomb,
    members,
    npy,
    npy_with_header,
    patch_directory,
)
from synthesis.knots import fit_examples
from throw_env.codec import ACTION_TOLERANCE, DEFAULT_KNOTS
from throw_env.env import BASKET_TOLERANCE, BasketThrowEnv

SYNTHESIZERS: dict[str, Callable[..., object]] = {
    "LWRSynthesizer": LWRSynthesizer,
    "LWRSynthesizer(linear)": lambda **kw: LWRSynthesizer("linear", **kw),
    "CoefficientInterpolator": CoefficientInterpolator,
    "NearestExample": NearestExample,
}
SPARSE_SUPPORT = ("no example carries weight", "too few examples carry weight")
"""The documented refusals of LWR at goals inside the hull that no example's kernel reaches
(scattered libraries; Eq. 8's radii leave holes), or fewer than r + 1 (locally linear)."""
LOW, HIGH = np.array([1.2, 0.1]), np.array([5.2, 2.1])
DTYPES = ["<f8", ">f8", "<f4", "<i8", "|u1", "|b1", "<c16", "<U5", "|S3", "<M8[s]", "|O", "|V8"]
Check = Callable[[object], "str | None"]


class Tally:
    """Counts of one entry point: tried, accepted, refused by exception type, failures."""

    def __init__(self, name: str, expected: tuple[type[BaseException], ...]) -> None:
        self.name, self.expected = name, expected
        self.tried = self.accepted = 0
        self.refused: Counter[str] = Counter()
        self.failures: list[str] = []

    def run(
        self, label: str, call: Callable[[], object], check: Check, refusal: str | tuple
    ) -> None:
        """One try. ``refusal``: "may" (refusing is fine), "must" (accepting fails),
        "never" (refusing fails), or texts one of which a refusal must contain."""
        self.tried += 1
        try:
            result = call()
        except self.expected as exc:
            texts = (refusal,) if isinstance(refusal, str) else refusal
            fine = refusal in ("may", "must") or (
                refusal != "never" and any(text in str(exc) for text in texts)
            )
            fine &= not isinstance(exc, np.linalg.LinAlgError)  # "Singular matrix" explains nothing
            if fine:
                self.refused[type(exc).__name__] += 1
            else:
                self.failures.append(f"{label}: refused: {type(exc).__name__}: {exc}"[:300])
            return
        except Exception as exc:  # anything else is what fuzzing looks for
            self.failures.append(f"{label}: {type(exc).__name__}: {exc}"[:300])
            return
        problem = "accepted, must be refused" if refusal == "must" else check(result)
        if problem:
            self.failures.append(f"{label}: {problem}"[:300])
        else:
            self.accepted += 1

    def figures(self) -> dict:
        refused = dict(sorted(self.refused.items()))
        return {"tried": self.tried, "accepted": self.accepted, "refused": refused,
                "failures": len(self.failures), "first_failures": self.failures[:5]}  # fmt: skip


def pick(rng: np.random.Generator, items: list) -> object:
    """One of ``items``, uniformly (numpy's ``choice`` wants items of one shape)."""
    return items[int(rng.integers(len(items)))]


# ------------------------------------------------------------------ libraries
def shape(s: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """A smooth rest-to-rest 3-D path (n, 3) (m) whose shape depends on the goal (m)."""
    (x, z), w = goal, np.pi * s**3 * (10 - 15 * s + 6 * s**2)
    y = 0.05 * np.sin(2 * w) * z**2
    return np.column_stack([0.3 * x * np.sin(w), y, 0.5 * z * np.cos(w) + 0.1 * np.sin(3 * w) * x])


def library(goals: np.ndarray, rate: float = 500.0) -> MovementLibrary:
    """Examples following :func:`shape` for T = 0.8 + 0.05 x + 0.03 z (s), at ``rate`` Hz."""
    durations = 0.8 + 0.05 * goals[:, 0] + 0.03 * goals[:, 1]
    times = [np.linspace(0.0, T, int(np.ceil(T * rate)) + 1) for T in durations]
    paths = [shape(t / T, g) for t, T, g in zip(times, durations, goals, strict=True)]
    return MovementLibrary(goals, paths, durations, 0.5 + 0.01 * goals[:, 0], "cartesian",
                           "xyz", times=times)  # fmt: skip


def grid(nx: int, nz: int) -> np.ndarray:
    """(nx nz, 2) goals on a grid over the paper's area (m)."""
    xs, zs = np.linspace(LOW[0], HIGH[0], nx), np.linspace(LOW[1], HIGH[1], nz)
    return np.array([(x, z) for x in xs for z in zs])


# --------------------------------------------------------------- hostile files
def mutate(rng: np.random.Generator, raw: bytes) -> bytes:
    """``raw`` with 1-4 random bit flips, truncations, insertions or overwrites."""
    data = bytearray(raw)
    for _ in range(rng.integers(1, 5)):
        at, kind = int(rng.integers(0, max(1, len(data)))), int(rng.integers(4))
        if kind == 0 and data:
            data[at] ^= 1 << int(rng.integers(8))
        elif kind == 1:
            del data[at:]
        else:
            chunk = rng.bytes(int(rng.integers(1, 32)))
            data[at : at + (len(chunk) if kind == 3 else 0)] = chunk
    return bytes(data)


def bomb(rng: np.random.Generator) -> bytes:
    """A deflated member holding up to 512 MiB of zeros, its size declared or understated."""
    raw = deflate_bomb("goals", int(rng.integers(1, 512)) << 20)
    if rng.random() < 0.5:
        return raw
    return patch_directory(raw, None, file_size=int(rng.integers(4096)))


def hostile_file(rng: np.random.Generator, raw: bytes, parts: dict) -> tuple[str, bytes]:
    """A random hostile variant of the valid library file ``raw`` (members ``parts``)."""
    parts, name = dict(parts), str(rng.choice(sorted(parts)))
    kinds = ["bytes", "mutated", "member", "array", "header", "zip", "bomb"]
    kind = str(rng.choice(kinds, p=[0.1, 0.2, 0.2, 0.2, 0.2, 0.09, 0.01]))
    if kind == "bytes":
        return kind, rng.bytes(int(rng.integers(0, 4096)))
    if kind == "mutated":
        return kind, mutate(rng, raw)
    if kind == "zip":
        field = {8: "flag_bits", 10: "compress_type"}[int(rng.choice([8, 10]))]
        return kind, patch_directory(raw, None, **{field: int(rng.integers(2**16))})
    if kind == "bomb":
        return kind, bomb(rng)
    if kind == "member":
        parts[name] = mutate(rng, parts[name])
    elif kind == "array":
        dtype = np.dtype(str(rng.choice(DTYPES)))
        dims = tuple(int(d) for d in rng.integers(0, 5, size=rng.integers(0, 4)))
        values = rng.normal(size=dims) * 10.0 ** rng.integers(-3, 300)
        parts[name] = npy(np.zeros(dims, dtype) if dtype.kind in "OVMSU" else values.astype(dtype))
    else:
        dims = tuple(int(d) for d in rng.integers(-2, 2**62, size=rng.integers(0, 4)))
        text = f"{{'descr': '{rng.choice(DTYPES)}', 'fortran_order': False, 'shape': {dims}, }}"
        if rng.random() < 0.3:
            text = str(rng.choice(["(", "[", "{'a': "])) * int(rng.integers(1, 3000))
        data, version = rng.bytes(int(rng.integers(64))), int(rng.integers(1, 4))
        parts[name] = npy_with_header(text, data, version)
    compression = zipfile.ZIP_DEFLATED if rng.random() < 0.3 else zipfile.ZIP_STORED
    return kind, archive(parts, compression)


def fuzz_library_files(rng: np.random.Generator, n: int, folder: Path) -> list[Tally]:
    tally = Tally("MovementLibrary.load", (LibraryFormatError,))
    raw = library(grid(2, 2), rate=50.0).save(folder / "valid.npz").read_bytes()
    parts = members(raw)
    path = folder / "hostile.npz"

    def check(result: object) -> str | None:
        ok = isinstance(result, MovementLibrary) and np.all(np.isfinite(result.goals))
        return None if ok else "accepted an invalid library"

    for _ in range(n):
        kind, data = hostile_file(rng, raw, parts)
        path.write_bytes(data)
        tally.run(kind, lambda: MovementLibrary.load(path), check, "may")
    return [tally]


# ------------------------------------------------------------------------ env
def actions(rng: np.random.Generator, size: int) -> tuple[str, object, str, str, object]:
    """(kind, an in-box action, kind, a hostile action, ...): one of each per try."""
    sign = rng.choice([-1.0, 1.0], size)
    in_box = {
        "uniform": lambda: rng.uniform(-1, 1, size).astype(np.float32),
        "corners": lambda: sign,
        "tolerance": lambda: sign * (1 + rng.uniform(0, ACTION_TOLERANCE, size)),
        "smooth": lambda: np.clip(np.cumsum(rng.normal(0, 0.2, size)), -1, 1),
    }
    a = rng.uniform(-1, 1, size)
    spots = rng.random(size) < 0.01
    hostile = {
        "str": lambda: "0.5", "None": lambda: None, "dict": lambda: {"action": a},
        "complex": lambda: a + 1j * rng.normal(size=size), "bytes": lambda: a.tobytes(),
        "objects": lambda: np.array([*a[:-1], object()], dtype=object),
        "ragged": lambda: [list(a[:3]), list(a[3:])], "batch": lambda: a[None],
        "shape": lambda: rng.uniform(-1, 1, int(rng.integers(0, 2 * size))),
        "nan": lambda: np.where(spots, np.nan, a), "list": lambda: a.tolist(),
        "beyond": lambda: np.where(spots, sign * (1 + 10.0 ** rng.uniform(-5.9, 1)), a),
        "bool": lambda: rng.random(size) < 0.5,
    }  # fmt: skip
    good, bad = str(rng.choice(list(in_box))), str(rng.choice(list(hostile)))
    return good, in_box[good](), bad, hostile[bad]()


def resets(rng: np.random.Generator, env: BasketThrowEnv) -> tuple[str, dict, str]:
    """(kind, keyword arguments of reset, refusal mode)."""
    low, high = np.array(env.task.area.low), np.array(env.task.area.high)
    near = np.where(rng.random(2) < 0.5, low, high) + rng.normal(0, BASKET_TOLERANCE, 2)
    basket = rng.uniform(low, high) + rng.choice([-1, 0, 1], 2) * 10.0 ** rng.uniform(-8, 0, 2)
    outside = not env.task.area.contains(basket, tol=BASKET_TOLERANCE)
    odd = [[1.0, 2.0], "basket", {"baskets": basket}, {}, None, {"basket": None}]
    choices = {
        "basket": ({"options": {"basket": basket}}, "must" if outside else "never"),
        "edge": ({"options": {"basket": near}}, "outside the area"),
        "nan": ({"options": {"basket": [np.nan, 1.0]}}, "must"),
        "types": ({"options": {"basket": pick(rng, ["a", {"x": 3}, (1, 2, 3), 1j])}}, "must"),
        "options": ({"options": pick(rng, odd)}, "may"),
        "seed": ({"seed": pick(rng, [1, -1, 2.5, "7", np.int64(3), None, True])}, "may"),
    }
    kind = str(rng.choice(list(choices)))
    return kind, *choices[kind]


def fuzz_env(rng: np.random.Generator, n: int) -> list[Tally]:
    env = BasketThrowEnv()
    size = env.action_space.shape[0]

    def step_check(out: object) -> str | None:
        obs, reward, terminated, _, info = out
        if not env.observation_space.contains(obs):
            return f"observation {obs} outside observation_space"
        if not (np.isfinite(reward) and -env.max_error <= reward <= 0 and terminated):
            return f"reward {reward}, terminated {terminated}"
        finite = all(np.all(np.isfinite(info[k])) for k in ("release_position", "crossing_point"))
        tracked = np.isfinite(info["tracking_rmse"]) or info["unstable"]
        return None if finite and tracked else "non-finite info"

    def reset_check(out: object) -> str | None:
        inside = env.observation_space.contains(out[0])
        return None if inside else f"observation {out[0]} outside observation_space"

    names = ["env.step (in-box actions)", "env.step (hostile)", "env.reset"]
    in_box, hostile, reset = (Tally(name, (TypeError, ValueError)) for name in names)
    for _ in range(n):
        env.reset(seed=int(rng.integers(2**31)))
        good, a, bad, b = actions(rng, size)
        in_box.run(good, lambda a=a: env.step(a), step_check, "never")
        hostile.run(bad, lambda b=b: env.step(b), step_check, "may")
        kind, kwargs, mode = resets(rng, env)
        reset.run(kind, lambda k=kwargs: env.reset(**k), reset_check, mode)
    return [in_box, hostile, reset]


# ---------------------------------------------------------------- synthesizers
def goals_of(rng: np.random.Generator, kind: str, goals: np.ndarray) -> object:
    inside = rng.dirichlet(np.full(len(goals), rng.choice([0.1, 1.0])), rng.integers(1, 5)) @ goals
    if kind == "inside":
        return inside
    if kind == "outside":  # beyond a vertex of the hull
        vertex = goals[rng.choice(ConvexHull(goals).vertices)]
        beyond = vertex + 10.0 ** rng.uniform(-7, 1) * (vertex - goals.mean(axis=0))
        return np.vstack([inside, beyond])
    if kind == "nan":
        inside[int(rng.integers(len(inside))), int(rng.integers(2))] = pick(rng, [np.nan, np.inf])
        return inside
    if kind == "shape":
        return rng.uniform(0, 5, pick(rng, [(3,), (1,), (1, 3), (2, 1), (2, 2, 2), ()]))
    return pick(rng, ["3, 1", None, {"x": 1}, [1j, 2.0], object()])


def synthesis_check(result: object) -> str | None:
    timing = result if isinstance(result, tuple) else (result.durations, result.release_phases)
    if not (np.all(timing[0] > 0) and np.all((timing[1] > 0) & (timing[1] < 1))):
        return f"T {timing[0]}, s_r {timing[1]}"
    if not isinstance(result, tuple) and not np.all(np.isfinite(result.coefficients)):
        return "non-finite coefficients"
    return None


def fuzz_synthesizers(rng: np.random.Generator, n: int) -> list[Tally]:
    libraries = [library(grid(5, 3)), library(rng.uniform(LOW, HIGH, (12, 2)))]
    tallies = []
    for name in [*SYNTHESIZERS, "TimingModel"]:
        fitted = []
        for lib in libraries:
            if name == "TimingModel":
                model = TimingModel().fit(lib.goals, lib.durations, lib.release_phases)
                fitted.append((lib, model.predict))
            else:
                fitted.append((lib, SYNTHESIZERS[name]().fit(lib).synthesize_batch))
        method = "predict" if name == "TimingModel" else "synthesize_batch"
        tally = Tally(f"{name}.{method}", (TypeError, ValueError))
        for _ in range(n):
            which = int(rng.integers(2))
            lib, run = fitted[which]
            kind = str(rng.choice(["inside", "outside", "nan", "shape", "type"]))
            sparse = name.startswith("LWRSynthesizer") and which == 1
            mode = {"inside": SPARSE_SUPPORT if sparse else "never", "outside": "convex hull"}
            goals = goals_of(rng, kind, lib.goals)
            tally.run(kind, lambda r=run, g=goals: r(g), synthesis_check, mode.get(kind, "must"))
        tallies.append(tally)
    return tallies


def fuzz_fits(rng: np.random.Generator, n: int) -> list[Tally]:
    tally = Tally("synthesizer.fit (random libraries)", (TypeError, ValueError))
    s = np.linspace(0.0, 1.0, 2001)
    for _ in range(n):
        k, rate = int(rng.integers(1, 13)), float(rng.choice([10, 20, 30, 50, 100, 150, 200, 500]))
        goals = rng.uniform(LOW, HIGH, (k, 2))
        duplicated = k > 1 and rng.random() < 0.2
        goals[-1] = goals[0] if duplicated else goals[-1]
        lib, name, fixed = library(goals, rate), str(rng.choice(list(SYNTHESIZERS))), rng.random()
        make, fixed = SYNTHESIZERS[name], fixed < 0.3

        def check(synth: object, lib: MovementLibrary = lib) -> str | None:
            """Synthesis at the goals' centroid works, and every example's fit on the
            knots stays within 1 cm of the true movement between its samples."""
            try:
                problem = synthesis_check(synth.synthesize_batch(lib.goals.mean(axis=0)[None]))
            except ValueError as exc:  # only LWR may refuse, where its kernels leave holes
                sparse = any(text in str(exc) for text in SPARSE_SUPPORT)
                problem = None if sparse else f"centroid refused: {exc}"
            fits = fit_examples(lib, synth.knots)
            worst = max(float(np.abs(BSpline(synth.knots, c, 5)(s) - shape(s, g)).max())
                        for c, g in zip(fits.coefficients, lib.goals, strict=True))  # fmt: skip
            return problem or (f"fit error {worst:.3g} m" if worst > 0.01 else None)

        label = f"{name} K={k} {rate:g} Hz" + " fixed knots" * fixed + " duplicated" * duplicated
        call = lambda m=make, f=fixed, lb=lib: m(**({"knots": DEFAULT_KNOTS} if f else {})).fit(lb)  # noqa: E731
        tally.run(label, call, check, "must" if duplicated or k < 2 else "may")
    return [tally]
