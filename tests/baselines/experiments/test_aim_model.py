"""The aim model (learning a robot's systematic miss from its throws) and the noise floor's
spread estimator."""

import json

import numpy as np
import pytest

from baselines.experiments import learning as lr
from baselines.experiments.aim_model import PRIOR_WEIGHT, AimedSynthesizer, AimModel
from baselines.experiments.learning_run import load_learned, run_learning
from baselines.experiments.robot import FLOOR_ESTIMATOR, floor_misses
from baselines.policies import SynthesisPolicy
from synthesis.lwr import LWRSynthesizer
from throw_env.codec import DEFAULT_KNOTS
from throw_env.task import PAPER_AREA

RNG = np.random.default_rng(0)
AIMS = PAPER_AREA.sample(RNG, 400)


def test_the_offset_is_the_weighted_mean_shrunk_by_the_prior():
    model = AimModel(AIMS, np.full(len(AIMS), 0.12), bandwidth=0.8)
    q = PAPER_AREA.sample(np.random.default_rng(1), 50)
    r = np.linalg.norm(AIMS[None] - q[:, None], axis=2) / 0.8
    total = (np.clip(1 - r**3, 0, None) ** 3).sum(axis=1)
    np.testing.assert_allclose(model.offset(q), 0.12 * total / (total + PRIOR_WEIGHT), rtol=1e-12)
    far = np.array([[40.0, 40.0]])  # no throw within the bandwidth: aimed at itself
    assert model.offset(far)[0] == 0.0
    empty = AimModel(np.zeros((0, 2)), np.zeros(0), 0.8)
    np.testing.assert_array_equal(empty.aims_for(q), q)


def test_aims_for_solves_the_fixed_point_of_a_smooth_offset():
    field = lambda a: 0.05 + 0.02 * a[:, 0] - 0.03 * a[:, 1]  # noqa: E731 (m)
    model = AimModel(AIMS, field(AIMS), bandwidth=0.8)
    targets = PAPER_AREA.shrunk(0.5).sample(np.random.default_rng(2), 30)
    aims = model.aims_for(targets)
    np.testing.assert_array_equal(aims[:, 1], targets[:, 1])  # only the distance moves
    # a = t - b(a): after the iterations the residual is b's contraction (|db/da| < 0.1)^4
    residual = aims[:, 0] + model.offset(aims) - targets[:, 0]
    assert np.abs(residual).max() < 1e-4
    assert np.abs(aims[:, 0] - targets[:, 0]).min() > 0.01  # it did move them


def test_bad_aim_models_are_refused():
    with pytest.raises(ValueError, match="offsets"):
        AimModel(AIMS, np.zeros(3), 0.8)
    with pytest.raises(ValueError, match="finite"):
        AimModel(AIMS, np.full(len(AIMS), np.nan), 0.8)
    with pytest.raises(ValueError, match="bandwidth"):
        AimModel(AIMS, np.zeros(len(AIMS)), 0.0)
    with pytest.raises(ValueError, match="active"):
        lr.LearningSettings(learn_by="aim", active=True)
    with pytest.raises(ValueError, match="learn_by"):
        lr.LearningSettings(learn_by="guess")
    with pytest.raises(ValueError, match="aim_bandwidth"):
        lr.LearningSettings(learn_by="aim", aim_bandwidth=-1.0)


def test_an_aimed_synthesizer_synthesizes_at_the_aims(libraries, env):
    synthesizer = LWRSynthesizer(knots=DEFAULT_KNOTS).fit(libraries.paper(1.0, "joint"))
    baskets = PAPER_AREA.sample(np.random.default_rng(3), 7)
    none = AimedSynthesizer(synthesizer, AimModel(np.zeros((0, 2)), np.zeros(0), 0.8))
    want = synthesizer.synthesize_batch(baskets)
    np.testing.assert_array_equal(none.synthesize_batch(baskets).coefficients, want.coefficients)
    model = AimModel(AIMS, np.full(len(AIMS), 0.1), 0.8)
    aimed = AimedSynthesizer(synthesizer, model).synthesize_batch(baskets)
    at_aims = synthesizer.synthesize_batch(model.aims_for(baskets))
    np.testing.assert_array_equal(aimed.coefficients, at_aims.coefficients)
    np.testing.assert_array_equal(aimed.durations, at_aims.durations)
    policy = SynthesisPolicy(AimedSynthesizer(synthesizer, model), env)  # the env's knots
    want_actions, _ = SynthesisPolicy(synthesizer, env).predict(model.aims_for(baskets))
    np.testing.assert_array_equal(policy.predict(baskets)[0], want_actions)


def test_the_floor_reads_the_spread_about_the_true_mean():
    """2-D Gaussian landings of spread sigma: |deviation from the true mean| has mean
    sigma sqrt(pi / 2); the deviation from the mean of n landings has sqrt((n-1)/n) of that,
    which the estimator scales back, for every n."""
    sigma, q = 0.1, 40000
    rng = np.random.default_rng(4)
    want = sigma * np.sqrt(np.pi / 2)
    for n in (2, 4, 16):
        landings = 3.0 + sigma * rng.standard_normal((q, n, 2))
        got = floor_misses(landings, np.zeros_like(landings)).mean()
        # the estimate's standard error: sigma sqrt((4 - pi) / 2) / sqrt(q n) < 3.3e-4 m
        assert abs(got - want) < 5 * sigma * np.sqrt((4 - np.pi) / 2) / np.sqrt(q * n)
        naive = np.linalg.norm(landings - landings.mean(1, keepdims=True), axis=2).mean()
        np.testing.assert_allclose(naive, want * np.sqrt((n - 1) / n), rtol=0.01)
    with pytest.raises(ValueError, match="n >= 2"):
        floor_misses(np.zeros((3, 1, 2)), np.zeros((3, 1, 2)))


AIM_RUN = lr.LearningSettings(start_grid=1.0, seed=2, round_size=10, n_held_out=12,
                              robot="realistic", robot_seed=1, timing_smoothing=0.1,
                              learn_by="aim")  # fmt: skip


def test_an_aim_run_keeps_its_examples_resumes_exactly_and_reloads(tmp_path):
    execute = lr.physics_executor(1, "realistic", 1)
    whole = run_learning(tmp_path / "whole", AIM_RUN, 20, execute)
    run_learning(tmp_path / "parts", AIM_RUN, 10, execute)
    parts = run_learning(tmp_path / "parts", AIM_RUN, 20, execute)

    def timeless(curve):
        return [{k: v for k, v in row.items() if not k.endswith("_s")} for row in curve]

    assert timeless(parts["curve"]) == timeless(whole["curve"])
    assert [row["examples"] for row in whole["curve"]] == [15, 15, 15]  # not extended
    assert whole["curve"][1]["mean_cm"] != whole["curve"][2]["mean_cm"]
    reloaded = load_learned(tmp_path / "whole")
    assert isinstance(reloaded, AimedSynthesizer) and len(reloaded.model.aims) == 20
    throws = np.load(tmp_path / "whole" / "throws.npz")
    # the second round was aimed by the first round's model: its aims are not its baskets
    baskets = lr.round_baskets(AIM_RUN, 1, PAPER_AREA)
    assert np.abs(throws["aimed"][10:, 0] - baskets[:, 0]).max() > 1e-3
    np.testing.assert_array_equal(throws["aimed"][:10], lr.round_baskets(AIM_RUN, 0, PAPER_AREA))
    floor = whole["noise_floor"]
    assert floor["estimator"] == FLOOR_ESTIMATOR and 0 < floor["mean_cm"] < 100
    # a floor recorded by another estimator is measured again, not reused
    state_path = tmp_path / "whole" / "state.json"
    state = json.loads(state_path.read_text())
    state["noise_floor"] = {"throws": 20, "repeats": 4, "mean_cm": -1.0}
    state_path.write_text(json.dumps(state))
    again = run_learning(tmp_path / "whole", AIM_RUN, 20, execute)
    assert again["noise_floor"]["mean_cm"] == pytest.approx(floor["mean_cm"], rel=1e-12)
