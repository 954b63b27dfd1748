"""Study folders without Ray: a failed Ray start leaves nothing that blocks the rerun, a bad
record is a clear error, and Tune's state is restored only when its hashes are recorded."""

import json
import os

import pytest

from baselines.study import run as study_run
from baselines.study import search as study_search
from baselines.study.run import StudyError, StudySpec, run_study
from baselines.study.tune_state import (
    TuneStateError,
    is_verified,
    restore_tuner,
    set_aside,
    state_hashes,
)

SPEC = StudySpec(methods=("ppo",), seeds=(0,), budgets={"ppo": 10})


def _no_ray(address, num_cpus=None):
    raise RuntimeError("Ray did not start")


def test_a_failed_ray_start_leaves_nothing_that_blocks_the_rerun(tmp_path, monkeypatch):
    monkeypatch.setattr(study_run, "start_ray", _no_ray)
    for _ in range(2):  # the rerun meets the same error, not "already holds this study"
        with pytest.raises(RuntimeError, match="Ray did not start"):
            run_study(SPEC, tmp_path)
    assert not (tmp_path / "study.json").exists()


def test_a_bad_study_record_is_a_clear_error(tmp_path, monkeypatch):
    monkeypatch.setattr(study_run, "start_ray", _no_ray)
    (tmp_path / "study.json").write_text("{not json")
    with pytest.raises(StudyError, match="not a study record"):
        run_study(SPEC, tmp_path, resume=True)
    (tmp_path / "study.json").unlink()
    os.symlink("/dev/zero", tmp_path / "study.json")
    with pytest.raises(StudyError, match="not a regular file"):
        run_study(SPEC, tmp_path, resume=True)


def test_tune_state_is_verified_file_by_file(tmp_path):
    experiment = tmp_path / "tune" / "study"
    assert state_hashes(experiment) is None
    experiment.mkdir(parents=True)
    (experiment / "tuner.pkl").write_bytes(b"state")
    (experiment / "trial_0").mkdir()  # trial folders are not Tune's restored state
    recorded = state_hashes(experiment)
    assert list(recorded) == ["tuner.pkl"]
    assert is_verified(experiment, recorded)
    assert not is_verified(experiment, None) and not is_verified(experiment, {})
    (experiment / "experiment_state.json").write_text("{}")  # a file the record lacks
    assert not is_verified(experiment, recorded)
    (experiment / "experiment_state.json").unlink()
    (experiment / "tuner.pkl").write_bytes(b"crafted")
    assert not is_verified(experiment, recorded)
    os.symlink("/dev/zero", experiment / "link")  # never read
    assert state_hashes(experiment) is None
    moved = set_aside(experiment)
    assert moved.name == "study.unverified-1" and not experiment.exists()


def test_unverified_tune_state_is_set_aside_unread(tmp_path, capsys):
    experiment = tmp_path / "study"
    experiment.mkdir()
    (experiment / "tuner.pkl").write_bytes(b"crafted")
    assert not study_run._restorable(experiment, {"tune_state": {"tuner.pkl": "0" * 64}})
    assert (tmp_path / "study.unverified-1" / "tuner.pkl").exists()
    assert "not read" in capsys.readouterr().out
    experiment.mkdir()
    (experiment / "tuner.pkl").write_bytes(b"ours")
    assert study_run._restorable(experiment, {"tune_state": state_hashes(experiment)})


def test_a_search_refuses_unrecorded_tune_state(tmp_path):
    experiment = tmp_path / "tune" / "search"
    experiment.mkdir(parents=True)
    (experiment / "tuner.pkl").write_bytes(b"crafted")
    record = tmp_path / study_search.SEARCH_RECORD
    with pytest.raises(StudyError, match="resuming would unpickle it"):
        study_search._require_verified(experiment, record)
    record.write_text(json.dumps({"tune_state": state_hashes(experiment)}))
    study_search._require_verified(experiment, record)


def test_ray_starts_a_local_instance_of_its_own(monkeypatch):
    ray = pytest.importorskip("ray")
    calls = []
    monkeypatch.setattr(ray, "is_initialized", lambda: False)
    monkeypatch.setattr(ray, "init", lambda **kwargs: calls.append(kwargs))
    assert study_run.start_ray(None, 3)
    assert calls[-1]["address"] == "local" and calls[-1]["num_cpus"] == 3
    assert study_run.start_ray("host:6379")
    assert calls[-1]["address"] == "host:6379"


def test_state_tune_cannot_restore_is_a_clear_error(tmp_path):
    pytest.importorskip("ray.tune")
    experiment = tmp_path / "study"
    experiment.mkdir()
    (experiment / "tuner.pkl").write_bytes(b"not a pickle")
    with pytest.raises(TuneStateError, match="could not restore"):
        restore_tuner(experiment, study_run.run_trial)
