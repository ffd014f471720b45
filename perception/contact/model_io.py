"""Contact-model files: skops (no pickle), loaded only when every type in them is trusted, and
accepted only when the model in them can work.

:func:`load_contact_model` reads the file within :mod:`perception.limits` (a regular file of at
most 64 MiB, a zip archive of at most 1000 members and 256 MiB declared uncompressed: no zip
bomb), lists its types with ``skops.io.get_untrusted_types`` and refuses any that is not in
:data:`TRUSTED_TYPES` (skops's own defaults, numpy arrays and scikit-learn's SVC among them, are
trusted by skops itself), loads with that explicit list, and then checks the model with
:func:`check_contact_model`: a model that loads but cannot work (zero or non-finite normalisers,
another estimator than an RBF ``SVC``, the wrong feature count, inconsistent fitted arrays) is
refused at load, naming the field, not at the first wrench of an insertion.
"""

from __future__ import annotations

import io
import math
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import skops.io as sio
from sklearn.svm import SVC

from perception.boundedio import read_bytes, short
from perception.contact.classifier import ContactClassifier, FastContactGate
from perception.errors import ModelFileError
from perception.limits import (
    MAX_ABS_VALUE,
    MAX_MODEL_BYTES,
    MAX_MODEL_MEMBERS,
    MAX_MODEL_UNCOMPRESSED_BYTES,
    MAX_SUPPORT_VECTORS,
)

#: types beyond skops's defaults that a contact-model file may contain
TRUSTED_TYPES: tuple[str, ...] = ("perception.contact.classifier.ContactClassifier",)
#: names of the four normalisers, in their order
NORMALIZER_NAMES = ("max|Fx|", "max|Fy|", "max|Mx|", "max|My|")
#: wrenches the loaded model is tried on: the fast gate and scikit-learn must agree on them
_PROBE = np.array([[0.0, 0.0, -5.0, 0.0, 0.0, 0.0], [3.0, -2.0, -15.0, 0.3, -0.2, 0.0],
                   [-12.0, 8.0, -20.0, -1.5, 1.0, 0.1], [40.0, 40.0, -30.0, 4.0, 4.0, 0.2]])


def save_contact_model(path: str | Path, model: ContactClassifier) -> None:
    """Write a fitted model with ``skops.io.dump``.

    Raises:
        ModelFileError: ``model`` is not a fitted :class:`ContactClassifier`.
    """
    if not isinstance(model, ContactClassifier) or not hasattr(model, "svc_"):
        raise ModelFileError(f"expected a fitted ContactClassifier, got {type(model).__name__}")
    sio.dump(model, Path(path))


def load_contact_model(path: str | Path) -> ContactClassifier:
    """Read a model written by :func:`save_contact_model` and check that it can work.

    Raises:
        ModelFileError: missing, not a regular file, too large, not a skops archive, untrusted
            types (listed), or a model that cannot work (the field is named).
    """
    file = Path(path)
    try:
        data = read_bytes(file, MAX_MODEL_BYTES, "model file")
    except Exception as error:  # FileFormatError: the same message, in the model's family
        raise ModelFileError(str(error)) from None
    _check_archive(file, data)
    try:
        untrusted = sio.get_untrusted_types(data=data)
    except Exception as error:  # skops raises several kinds on corrupt archives
        raise ModelFileError(f"{file}: unreadable skops file ({type(error).__name__}: {short(str(error))})") from None
    unexpected = sorted(set(untrusted) - set(TRUSTED_TYPES))
    if unexpected:
        raise ModelFileError(
            f"{file}: refusing to load: it contains types that are not trusted for a contact model: "
            f"{', '.join(unexpected)} (trusted beyond skops defaults: {', '.join(TRUSTED_TYPES)})"
        )
    try:
        model = sio.load(io.BytesIO(data), trusted=list(TRUSTED_TYPES))
    except Exception as error:
        raise ModelFileError(f"{file}: could not load ({type(error).__name__}: {short(str(error))})") from None
    check_contact_model(model, str(file))
    return model


def _check_archive(file: Path, data: bytes) -> None:
    try:
        archive = zipfile.ZipFile(io.BytesIO(data))
    except (zipfile.BadZipFile, OSError, ValueError):
        raise ModelFileError(f"{file}: not a skops model file "
                             "(expected a zip archive written by skops.io.dump)") from None
    members = archive.infolist()
    if len(members) > MAX_MODEL_MEMBERS:
        raise ModelFileError(f"{file}: {len(members)} members in the archive, at most {MAX_MODEL_MEMBERS}")
    declared = sum(member.file_size for member in members)
    if declared > MAX_MODEL_UNCOMPRESSED_BYTES:
        raise ModelFileError(f"{file}: the archive unpacks to {declared} bytes, at most {MAX_MODEL_UNCOMPRESSED_BYTES}")


def check_contact_model(model: Any, source: str = "model") -> None:
    """Refuse a model that would load but could not gate an insertion.

    Checked: the type (:class:`ContactClassifier` around an RBF :class:`sklearn.svm.SVC`),
    ``sigma`` and ``C`` (finite, > 0), ``normalizers_`` (4 finite numbers in (0, 1e6]),
    ``n_features_in_`` (6 wrench components), ``classes_`` ([0, 1]), the SVC's gamma (finite,
    equal to 1 / (2 sigma^2)), feature count (2: eq. (8)), support vectors (1 to
    :data:`~perception.limits.MAX_SUPPORT_VECTORS`, finite), dual coefficients and intercept
    (finite, consistent with libsvm's own copies), and finally that the fast gate and
    scikit-learn give the same finite decisions on a few probe wrenches.

    Raises:
        ModelFileError: ``source: field 'NAME': what was expected, what was found``.
    """

    def fail(field: str, message: str) -> ModelFileError:
        return ModelFileError(f"{source}: field '{field}': {message}")

    if not isinstance(model, ContactClassifier):
        raise ModelFileError(f"{source}: expected a ContactClassifier, "
                             f"found a {type(model).__module__}.{type(model).__name__}")
    state = vars(model)
    for name in ("normalizers_", "svc_", "classes_", "n_features_in_"):
        if name not in state:
            raise fail(name, "missing: the ContactClassifier in the file is not fitted")
    for name in ("sigma", "C"):
        value = state.get(name)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
            raise fail(name, f"expected a finite number > 0, got {short(value)}")
    normalizers = _float_array(state["normalizers_"], (4,), "normalizers_", fail, finite=False)
    for index, (name, value) in enumerate(zip(NORMALIZER_NAMES, normalizers.tolist())):
        if not (math.isfinite(value) and 0.0 < value <= MAX_ABS_VALUE):
            raise fail(f"normalizers_[{index}]",
                       f"{name} must be a finite number in (0, {MAX_ABS_VALUE:g}], got {value!r}")
    if state["n_features_in_"] != 6:
        raise fail("n_features_in_",
                   f"expected 6 (a wrench: Fx, Fy, Fz, Mx, My, Mz), got {short(state['n_features_in_'])}")
    classes = np.asarray(state["classes_"])
    if classes.shape != (2,) or classes.tolist() != [0, 1]:
        raise fail("classes_", f"expected the labels [0, 1] (jammed, advance), got {short(classes.tolist())}")
    svc = state["svc_"]
    if type(svc) is not SVC:
        raise fail("svc_", f"expected a fitted sklearn.svm.SVC, found a {type(svc).__module__}.{type(svc).__name__}")
    _check_svc(vars(svc), float(model.gamma), classes, fail)
    _probe(model, fail)


def _float_array(value: Any, shape: tuple[int, ...], field: str, fail: Any, finite: bool = True) -> np.ndarray:
    if not isinstance(value, np.ndarray) or value.dtype.kind not in "iuf":
        raise fail(field, f"expected an array of numbers, found {type(value).__name__}")
    if value.shape != shape:
        raise fail(field, f"expected shape {shape}, got {value.shape}")
    array = value.astype(np.float64)
    if finite and not np.all(np.isfinite(array)):
        raise fail(field, f"expected finite numbers, got {short(array.tolist())}")
    return array


def _check_svc(svc: dict[str, Any], gamma: float, classes: np.ndarray, fail: Any) -> None:
    if svc.get("kernel") != "rbf":
        raise fail("svc_.kernel", f"expected 'rbf', got {short(svc.get('kernel'))}")
    for name in ("support_vectors_", "dual_coef_", "intercept_", "_dual_coef_", "_intercept_", "support_",
                 "_n_support", "_gamma", "shape_fit_", "_probA", "_probB", "classes_"):
        if name not in svc:
            raise fail(f"svc_.{name}", "missing: the SVC in the file is not fitted")
    fitted = svc["_gamma"]
    if isinstance(fitted, bool) or not isinstance(fitted, (int, float)) or not math.isfinite(fitted) or fitted <= 0:
        raise fail("svc_._gamma", f"expected a finite number > 0, got {short(fitted)}")
    if not math.isclose(fitted, gamma, rel_tol=1e-9):
        raise fail("svc_._gamma", f"{fitted!r} disagrees with sigma (1 / (2 sigma^2) = {gamma!r})")
    if svc.get("n_features_in_") != 2:
        raise fail("svc_.n_features_in_", f"expected 2 (the eq. (8) features), got {short(svc.get('n_features_in_'))}")
    if svc.get("_sparse") is not False or svc.get("fit_status_") != 0:
        raise fail("svc_", "expected a dense SVC whose fit converged (_sparse False, fit_status_ 0)")
    vectors = svc["support_vectors_"]
    count = vectors.shape[0] if isinstance(vectors, np.ndarray) and vectors.ndim == 2 else 0
    if not 1 <= count <= MAX_SUPPORT_VECTORS:
        raise fail("svc_.support_vectors_", f"expected 1 to {MAX_SUPPORT_VECTORS} support vectors of 2 features, "
                                            f"got shape {getattr(vectors, 'shape', None)}")
    if vectors.dtype != np.float64 or not vectors.flags.c_contiguous:
        raise fail("svc_.support_vectors_", f"expected a C-contiguous float64 array, got {vectors.dtype}")
    _float_array(vectors, (count, 2), "svc_.support_vectors_", fail)
    dual = _float_array(svc["dual_coef_"], (1, count), "svc_.dual_coef_", fail)
    intercept = _float_array(svc["intercept_"], (1,), "svc_.intercept_", fail)
    if not np.array_equal(_float_array(svc["_dual_coef_"], (1, count), "svc_._dual_coef_", fail), -dual):
        raise fail("svc_._dual_coef_", "disagrees with dual_coef_ (libsvm's copy must be its negative)")
    if not np.array_equal(_float_array(svc["_intercept_"], (1,), "svc_._intercept_", fail), -intercept):
        raise fail("svc_._intercept_", "disagrees with intercept_ (libsvm's copy must be its negative)")
    support, n_support = svc["support_"], svc["_n_support"]
    if not (isinstance(support, np.ndarray) and support.dtype == np.int32 and support.shape == (count,)):
        raise fail("svc_.support_", f"expected {count} int32 indices, got {short(getattr(support, 'shape', support))}")
    if not (isinstance(n_support, np.ndarray) and n_support.dtype == np.int32 and n_support.shape == (2,)
            and np.all(n_support >= 0) and int(n_support.sum()) == count):
        raise fail("svc_._n_support", f"expected 2 int32 counts adding up to {count}, got {short(n_support)}")
    for name in ("_probA", "_probB"):
        if not (isinstance(svc[name], np.ndarray) and svc[name].dtype == np.float64 and svc[name].size == 0):
            raise fail(f"svc_.{name}", "expected an empty array (the gate has no probability calibration)")
    if np.asarray(svc["classes_"]).tolist() != classes.tolist():
        raise fail("svc_.classes_", f"expected {classes.tolist()}, got {short(np.asarray(svc['classes_']).tolist())}")


def _probe(model: ContactClassifier, fail: Any) -> None:
    try:
        fast = np.array([FastContactGate(model).decision(wrench) for wrench in _PROBE])
        reference = model.decision_function(_PROBE)
    except (ValueError, TypeError, AttributeError, IndexError, FloatingPointError) as error:
        raise fail("svc_", f"the model cannot be evaluated ({type(error).__name__}: {short(str(error))})") from None
    if not (np.all(np.isfinite(fast)) and np.allclose(fast, reference, rtol=1e-6, atol=1e-9)):
        raise fail("svc_", f"the fast gate and scikit-learn disagree on probe wrenches ({short(fast.tolist())} vs "
                           f"{short(reference.tolist())})")
