"""A contact-model file that loads but cannot work is refused at load, naming the field.

The files are crafted the way an attacker or a broken tool would write them: a real fitted model
with one attribute changed, written by ``skops.io.dump`` (no pickle; only trusted types, so
skops itself accepts them), plus archives that are too large or too many.
"""

from __future__ import annotations

import copy
import os
import struct
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import skops.io as sio
from sklearn.linear_model import LogisticRegression
from sklearn.neighbors import KNeighborsClassifier
from sklearn.svm import SVC

from perception.contact import ContactClassifier, load_contact_model, save_contact_model, train_contact_classifier
from perception.contact.model_io import check_contact_model
from perception.contact.synthetic import synthetic_contact_samples
from perception.errors import ModelFileError
from perception.limits import MAX_MODEL_MEMBERS


@pytest.fixture(scope="module")
def model() -> ContactClassifier:
    return train_contact_classifier(*synthetic_contact_samples(120, seed=3)).model


def _set(name: str, value: Any) -> Callable[[ContactClassifier], None]:
    """Set attribute ``name`` (``svc_.x``: of the SVC) to ``value``, or to ``value(old)`` when callable."""
    def change(m: ContactClassifier) -> None:
        target = m.svc_ if name.startswith("svc_.") else m
        attribute = name.removeprefix("svc_.")
        setattr(target, attribute, value(getattr(target, attribute)) if callable(value) else value)
    return change


def _three_feature_svc(m: ContactClassifier) -> None:
    rng = np.random.default_rng(0)
    m.svc_ = SVC(gamma=m.gamma).fit(rng.normal(size=(30, 3)), np.r_[np.zeros(15), np.ones(15)].astype(int))


def _nan_at(index: tuple[int, ...]) -> Callable[[np.ndarray], np.ndarray]:
    def change(array: np.ndarray) -> np.ndarray:
        array = array.copy()
        array[index] = np.nan
        return array
    return change


CRAFTED: list[tuple[str, Callable[[ContactClassifier], None], str]] = [
    ("zero max|Fx|", _set("normalizers_", lambda v: np.r_[0.0, v[1:]]),
     r"field 'normalizers_\[0\]': max\|Fx\| must be a finite number in \(0, 1e\+06\], got 0\.0"),
    ("negative max|My|", _set("normalizers_", lambda v: np.r_[v[:3], -1.0]), r"field 'normalizers_\[3\]': max\|My\|"),
    ("infinite max|Mx|", _set("normalizers_", lambda v: np.r_[v[:2], np.inf, v[3]]),
     r"field 'normalizers_\[2\]': .*got inf"),
    ("NaN max|Fy|", _set("normalizers_", _nan_at((1,))), r"field 'normalizers_\[1\]': .*got nan"),
    ("three normalisers", _set("normalizers_", lambda v: v[:3]),
     r"field 'normalizers_': expected shape \(4,\), got \(3,\)"),
    ("normalisers as text", _set("normalizers_", np.array(["1", "2", "3", "4"])),
     r"field 'normalizers_': expected an array of numbers"),
    ("a logistic regression", _set("svc_", LogisticRegression().fit(np.eye(2), [0, 1])),
     r"field 'svc_': expected a fitted sklearn\.svm\.SVC, "
     r"found a sklearn\.linear_model\._logistic\.LogisticRegression"),
    ("k nearest neighbours", _set("svc_", KNeighborsClassifier(1).fit(np.eye(2), [0, 1])),
     r"field 'svc_': expected a fitted sklearn\.svm\.SVC"),
    ("an unfitted SVC", _set("svc_", SVC()), r"field 'svc_\.support_vectors_': missing"),
    ("a linear kernel", _set("svc_.kernel", "linear"), r"field 'svc_\.kernel': expected 'rbf', got 'linear'"),
    ("3 features", _three_feature_svc,
     r"field 'svc_\.n_features_in_': expected 2 \(the eq\. \(8\) features\), got 3"),
    ("5 wrench components", _set("n_features_in_", 5), r"field 'n_features_in_': expected 6"),
    ("support vectors of 3 columns", _set("svc_.support_vectors_", lambda v: np.c_[v, v[:, 0]]),
     r"field 'svc_\.support_vectors_': expected shape \(\d+, 2\), got \(\d+, 3\)"),
    ("NaN support vector", _set("svc_.support_vectors_", _nan_at((0, 1))),
     r"field 'svc_\.support_vectors_': expected finite numbers"),
    ("short dual coefficients", _set("svc_.dual_coef_", lambda v: v[:, :2]),
     r"field 'svc_\.dual_coef_': expected shape \(1, \d+\), got \(1, 2\)"),
    ("libsvm's copy changed", _set("svc_._dual_coef_", lambda v: v * 2),
     r"field 'svc_\._dual_coef_': disagrees with dual_coef_"),
    ("infinite intercept", _set("svc_.intercept_", np.array([np.inf])),
     r"field 'svc_\.intercept_': expected finite numbers"),
    ("support counts past the vectors", _set("svc_._n_support", lambda v: (v + 5).astype(np.int32)),
     r"field 'svc_\._n_support': expected 2 int32 counts adding up to \d+"),
    ("support indices as floats", _set("svc_.support_", lambda v: v.astype(float)),
     r"field 'svc_\.support_': expected \d+ int32 indices"),
    ("gamma not from sigma", _set("svc_._gamma", 3.0), r"field 'svc_\._gamma': 3\.0 disagrees with sigma"),
    ("zero gamma", _set("svc_._gamma", 0.0), r"field 'svc_\._gamma': expected a finite number > 0, got 0\.0"),
    ("NaN sigma", _set("sigma", float("nan")), r"field 'sigma': expected a finite number > 0, got nan"),
    ("labels 1 and 2", _set("classes_", np.array([1, 2])), r"field 'classes_': expected the labels \[0, 1\]"),
    ("probability arrays", _set("svc_._probA", np.array([1.0])), r"field 'svc_\._probA': expected an empty array"),
]


@pytest.mark.parametrize(("change", "message"), [(c, m) for _, c, m in CRAFTED], ids=[name for name, _, _ in CRAFTED])
def test_a_model_that_cannot_work_is_refused_naming_the_field(
        tmp_path: Path, model: ContactClassifier, change: Callable[[ContactClassifier], None], message: str) -> None:
    crafted = copy.deepcopy(model)
    change(crafted)
    path = tmp_path / "crafted.skops"
    sio.dump(crafted, path)  # skops, trusted types only: skops itself would load it
    assert set(sio.get_untrusted_types(file=path)) <= {"perception.contact.classifier.ContactClassifier"}
    with pytest.raises(ModelFileError, match=r"crafted\.skops: " + message):
        load_contact_model(path)


def test_the_shipped_and_a_fresh_model_pass(tmp_path: Path, model: ContactClassifier) -> None:
    path = tmp_path / "fresh.skops"
    save_contact_model(path, model)
    loaded = load_contact_model(path)
    check_contact_model(loaded)
    shipped = Path(__file__).resolve().parents[2] / "skills" / "data" / "contact_svm.skops"
    assert load_contact_model(shipped).normalizers_.shape == (4,)
    with pytest.raises(ModelFileError, match=r"unfitted: field 'normalizers_': missing: the ContactClassifier"):
        check_contact_model(ContactClassifier(), "unfitted")


def test_archive_limits(tmp_path: Path, model: ContactClassifier) -> None:
    good = tmp_path / "good.skops"
    sio.dump(model, good)
    data = bytearray(good.read_bytes())
    # a zip bomb: the central directory claims 4 GB for the schema
    at = data.rfind(b"PK\x01\x02")
    data[at + 24:at + 28] = struct.pack("<I", 0xFFFFFFF0)
    bomb = tmp_path / "bomb.skops"
    bomb.write_bytes(bytes(data))
    with pytest.raises(ModelFileError, match=r"bomb\.skops: the archive unpacks to \d+ bytes, at most 268435456"):
        load_contact_model(bomb)
    many = tmp_path / "many.skops"
    with zipfile.ZipFile(many, "w") as archive:
        for index in range(MAX_MODEL_MEMBERS + 1):
            archive.writestr(f"{index}.npy", b"")
    with pytest.raises(ModelFileError, match=rf"many\.skops: {MAX_MODEL_MEMBERS + 1} members in the archive, at most"):
        load_contact_model(many)
    fifo = tmp_path / "fifo.skops"
    os.mkfifo(fifo)
    with pytest.raises(ModelFileError, match=r"fifo\.skops: expected a regular file \(model file\), found a FIFO"):
        load_contact_model(fifo)
    with pytest.raises(ModelFileError, match=r"/dev/zero: expected a regular file"):
        load_contact_model("/dev/zero")
    truncated = tmp_path / "truncated.skops"
    truncated.write_bytes(good.read_bytes()[:200])
    with pytest.raises(ModelFileError, match=r"truncated\.skops: not a skops model file"):
        load_contact_model(truncated)
