"""Contact classifier: eq. (8) features, scikit-learn contract, fast path, training, model files."""

from __future__ import annotations

import pickle
import zipfile
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
import skops.io as sio
from sklearn.base import clone
from sklearn.exceptions import NotFittedError
from sklearn.svm import SVC
from sklearn.utils.estimator_checks import check_estimator

from perception.contact import (
    ContactClassifier, fit_normalizers, load_contact_csv, load_contact_model, save_contact_csv, save_contact_model,
    train_contact_classifier, wrench_features,
)
from perception.contact.synthetic import synthetic_contact_samples
from perception.errors import FileFormatError, InvalidInput, ModelFileError


@pytest.fixture(scope="module")
def data() -> tuple[np.ndarray, np.ndarray]:
    return synthetic_contact_samples(200, seed=1)


@pytest.fixture(scope="module")
def model(data) -> ContactClassifier:
    return ContactClassifier().fit(*data)


def test_features_are_eq8() -> None:
    wrenches = np.array([[10.0, -5.0, -20.0, 1.0, -2.0, 0.1], [-4.0, 2.5, -3.0, -0.5, 0.5, 0.0]])
    normalizers = fit_normalizers(wrenches)
    np.testing.assert_allclose(normalizers, [10.0, 5.0, 1.0, 2.0])
    features = wrench_features(wrenches, normalizers)
    np.testing.assert_allclose(features[0], [(10 / 10) ** 2 + (-5 / 5) ** 2, (1 / 1) ** 2 + (-2 / 2) ** 2])
    np.testing.assert_allclose(features[1], [(-4 / 10) ** 2 + (2.5 / 5) ** 2, (-0.5 / 1) ** 2 + (0.5 / 2) ** 2])
    # Fz and Mz do not matter; a component that never varies gets normaliser 1
    assert fit_normalizers(np.zeros((3, 6))).tolist() == [1.0, 1.0, 1.0, 1.0]
    with pytest.raises(InvalidInput, match=r"expected shape \(N, 6\)"):
        wrench_features(np.zeros((2, 5)), normalizers)


def test_default_kernel_is_sigma_one(model: ContactClassifier, data) -> None:
    assert model.sigma == 1.0 and model.gamma == 0.5 and model.svc_.gamma == 0.5 and model.svc_.kernel == "rbf"
    np.testing.assert_allclose(model.normalizers_, fit_normalizers(data[0]))
    assert model.n_features_in_ == 6 and model.classes_.tolist() == [0, 1]


def test_estimator_contract(data) -> None:
    estimator = ContactClassifier(sigma=0.7, C=3.0)
    assert estimator.get_params() == {"sigma": 0.7, "C": 3.0, "class_weight": None}
    copy = clone(estimator)
    assert copy.get_params() == estimator.get_params() and not hasattr(copy, "svc_")
    with pytest.raises(NotFittedError):
        estimator.predict(data[0][:2])
    assert estimator.fit(*data) is estimator
    assert estimator.get_params()["sigma"] == 0.7  # fit does not change parameters
    with pytest.raises(ValueError, match="6 columns"):
        ContactClassifier().fit(data[0][:, :4], data[1])
    with pytest.raises(ValueError, match="1 class"):
        ContactClassifier().fit(data[0], np.ones(len(data[1])))
    with pytest.raises(ValueError, match="features"):
        estimator.predict(data[0][:, :5])
    with pytest.raises(ValueError):
        estimator.predict(np.full((1, 6), np.nan))
    restored = pickle.loads(pickle.dumps(estimator))  # the sklearn contract; files use skops
    np.testing.assert_array_equal(restored.predict(data[0]), estimator.predict(data[0]))


# check_estimator feeds 2-10 random columns; a wrench gate only takes 6 (Fx..Mz)
NEEDS_ANY_WIDTH = "check data has 2-10 columns; the gate takes 6-column wrenches only"
WIDTH_CHECKS = [
    "check_fit_score_takes_y", "check_estimators_overwrite_params", "check_dont_overwrite_parameters",
    "check_estimators_fit_returns_self", "check_readonly_memmap_input", "check_n_features_in_after_fitting",
    "check_positive_only_tag_during_fit", "check_estimators_dtypes", "check_dtype_object", "check_pipeline_consistency",
    "check_estimators_nan_inf", "check_estimators_pickle", "check_f_contiguous_array_estimator",
    "check_classifier_data_not_an_array", "check_classifiers_classes", "check_classifiers_train", "check_supervised_y_2d",
    "check_class_weight_classifiers", "check_methods_sample_order_invariance", "check_methods_subset_invariance",
    "check_dict_unchanged", "check_fit_idempotent", "check_fit_check_is_fitted", "check_n_features_in",
    "check_fit2d_predict1d",
]


@pytest.mark.filterwarnings("ignore::sklearn.exceptions.SkipTestWarning")
def test_sklearn_check_estimator_other_checks_pass() -> None:
    # every check not listed must pass (check_estimator raises otherwise): parameters, cloning,
    # unfitted errors, one-label and regression-target errors, 1-sample / 1-feature messages, ...
    results = check_estimator(ContactClassifier(), expected_failed_checks={name: NEEDS_ANY_WIDTH for name in WIDTH_CHECKS},
                              on_fail=None)
    passed = {r["check_name"] for r in results if r["status"] == "passed"}
    assert {"check_estimators_unfitted", "check_classifiers_one_label", "check_classifiers_regression_target",
            "check_fit2d_1sample", "check_fit2d_1feature", "check_parameters_default_constructible",
            "check_get_params_invariance", "check_set_params", "check_no_attributes_set_in_init"} <= passed
    unexpected = [r["check_name"] for r in results if r["status"] == "failed" and r["check_name"] not in WIDTH_CHECKS]
    assert not unexpected


def test_fast_gate_identical_to_svc_predict_on_10k(model: ContactClassifier) -> None:
    # wide test set: the training range and well beyond it (large forces use the overflow-safe form)
    wrenches, _ = synthetic_contact_samples(10_000, seed=9)
    wrenches[:500] *= 30.0
    gate = model.fast_gate()
    fast = np.array([gate(w) for w in wrenches])
    reference = model.svc_.predict(wrench_features(wrenches, model.normalizers_))
    np.testing.assert_array_equal(fast, reference)
    np.testing.assert_array_equal(fast, model.predict(wrenches))
    decisions = np.array([gate.decision(w) for w in wrenches[500:]])
    np.testing.assert_allclose(decisions, model.decision_function(wrenches[500:]), atol=1e-10)
    assert gate.advance(wrenches[np.flatnonzero(reference == 1)[0]])


def test_training_report(data) -> None:
    report = train_contact_classifier(*data)
    assert report.samples == 200 and report.folds == 5 and len(report.fold_accuracy) == 5
    assert report.confusion.shape == (2, 2) and report.confusion.sum() == 200
    assert report.cv_accuracy == pytest.approx(np.trace(report.confusion) / 200)
    # the literature reports 88-94 % for SVM contact-state classifiers; these data separate as well
    assert 0.85 <= report.cv_accuracy <= 1.0
    assert "confusion" in report.summary() and "5-fold" in report.summary()
    again = train_contact_classifier(*data)
    assert again.fold_accuracy == report.fold_accuracy  # seeded folds
    with pytest.raises(InvalidInput, match="labels must be 0"):
        train_contact_classifier(data[0], data[1] + 1)
    with pytest.raises(InvalidInput, match="at least 5 samples"):
        train_contact_classifier(data[0][:12], np.r_[np.zeros(10), np.ones(2)])


def test_csv_round_trip_and_errors(tmp_path: Path, data) -> None:
    path = tmp_path / "contact.csv"
    save_contact_csv(path, *data)
    wrenches, labels = load_contact_csv(path)
    np.testing.assert_allclose(wrenches, data[0], rtol=1e-5, atol=1e-6)
    np.testing.assert_array_equal(labels, data[1])
    from perception.contact import train_contact_csv

    assert train_contact_csv(path).samples == len(labels)
    bad = tmp_path / "bad.csv"
    bad.write_text("Fx,Fy,Fz,Mx,My,Mz,label\n1,2,3,4,5,6,1\n1,2,x,4,5,6,0\n")
    with pytest.raises(FileFormatError, match=r"bad\.csv:3: column 'Fz': expected a number, got 'x'"):
        load_contact_csv(bad)
    bad.write_text("Fx,Fy,Fz,Mx,My,label\n")
    with pytest.raises(FileFormatError, match=r"bad\.csv:1: missing column\(s\) Mz"):
        load_contact_csv(bad)
    bad.write_text("Fx,Fy,Fz,Mx,My,Mz,label\n1,2,3,4,5,6,2\n")
    with pytest.raises(FileFormatError, match=r"bad\.csv:2: column 'label': expected 0 \(jammed\) or 1 \(advance\), got '2'"):
        load_contact_csv(bad)


def test_model_file_round_trip(tmp_path: Path, model: ContactClassifier, data) -> None:
    path = tmp_path / "contact.skops"
    save_contact_model(path, model)
    assert zipfile.is_zipfile(path)
    loaded = load_contact_model(path)
    np.testing.assert_array_equal(loaded.predict(data[0]), model.predict(data[0]))
    np.testing.assert_allclose(loaded.normalizers_, model.normalizers_)
    assert loaded.fast_gate()(data[0][0]) == model.fast_gate()(data[0][0])


class Payload:
    """Stands for an arbitrary class smuggled into a model file."""

    def __init__(self) -> None:
        self.command = "rm -rf /"


def test_crafted_model_files_are_refused(tmp_path: Path, model: ContactClassifier) -> None:
    crafted = tmp_path / "crafted.skops"
    sio.dump({"model": model, "extra": Payload(), "ratio": Fraction(1, 3)}, crafted)
    untrusted = sio.get_untrusted_types(file=crafted)
    assert any("Payload" in t for t in untrusted)
    with pytest.raises(ModelFileError, match=r"refusing to load: .*Payload.*fractions\.Fraction|refusing to load: .*fractions\.Fraction.*Payload"):
        load_contact_model(crafted)
    other = tmp_path / "svc.skops"
    sio.dump(SVC().fit([[0.0], [1.0]], [0, 1]), other)
    with pytest.raises(ModelFileError, match=r"expected a ContactClassifier, found a sklearn\.svm\._classes\.SVC"):
        load_contact_model(other)
    pickled = tmp_path / "pickled.skops"
    pickled.write_bytes(pickle.dumps(model))
    with pytest.raises(ModelFileError, match="not a skops model file"):
        load_contact_model(pickled)
    with pytest.raises(ModelFileError, match="model file not found"):
        load_contact_model(tmp_path / "none.skops")
    with pytest.raises(ModelFileError, match="fitted ContactClassifier"):
        save_contact_model(tmp_path / "x.skops", ContactClassifier())
