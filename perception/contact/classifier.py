"""The insertion gate: an RBF-kernel SVM on the eq. (8) contact features.

Labels: ``1`` = advance freely (the plug is aligned), ``0`` = jammed / misaligned (correct the
pose before pushing further). Inputs are wrenches ``[Fx, Fy, Fz, Mx, My, Mz]`` (N, N m), one
row per sample; the feature normalisers are learned in :meth:`ContactClassifier.fit`.

The kernel is the paper's ``K(x, v) = exp(-|x - v|^2 / (2 sigma^2))`` with sigma = 1, i.e.
scikit-learn's ``gamma = 1 / (2 sigma^2) = 0.5``. (The paper's eq. (10) prints the norm
without the square; the Gaussian RBF it names, and scikit-learn, square it.)
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.svm import SVC
from sklearn.utils.multiclass import check_classification_targets
from sklearn.utils.validation import check_is_fitted, validate_data

from perception.contact.features import ADVANCE, NORMALISED_COMPONENTS, fit_normalizers, wrench_features

FloatArray = NDArray[np.float64]
#: one wrench [Fx, Fy, Fz, Mx, My, Mz] (N, N m): a float64 array of shape (6,) or 6 numbers
Wrench = Sequence[float] | NDArray[np.float64]



class ContactClassifier(ClassifierMixin, BaseEstimator):
    """RBF SVM on eq. (8) features of 6-axis wrenches.

    Parameters:
        sigma: RBF width in feature units (gamma = 1 / (2 sigma^2)); the paper uses 1.
        C: SVM soft-margin penalty.
        class_weight: passed to :class:`sklearn.svm.SVC` (e.g. ``"balanced"``).

    Fitted attributes:
        normalizers_: ``(max|Fx|, max|Fy|, max|Mx|, max|My|)`` of the training wrenches (N, N m).
        svc_: the fitted :class:`~sklearn.svm.SVC` on the features.
        classes_: the labels seen in ``fit``.
        n_features_in_: 6.
    """

    def __init__(self, sigma: float = 1.0, C: float = 1.0, class_weight: dict | str | None = None) -> None:
        self.sigma = sigma
        self.C = C
        self.class_weight = class_weight

    @property
    def gamma(self) -> float:
        """scikit-learn's RBF ``gamma`` = 1 / (2 sigma^2)."""
        return 1.0 / (2.0 * float(self.sigma) ** 2)

    def fit(self, X: ArrayLike, y: ArrayLike) -> ContactClassifier:
        """Learn the normalisers and the SVM from wrenches (N, 6) and labels (N,)."""
        if not (isinstance(self.sigma, (int, float)) and self.sigma > 0):
            raise ValueError(f"sigma must be a positive number, got {self.sigma!r}")
        wrenches, labels = validate_data(self, X, y, dtype=np.float64)
        check_classification_targets(labels)
        classes = np.unique(labels)
        if len(classes) < 2:
            raise ValueError(f"the gate needs samples of both labels (1 advance, 0 jammed); "
                             f"got 1 class ({classes.tolist()})")
        if wrenches.shape[1] != 6:
            raise ValueError(f"X must be wrenches [Fx, Fy, Fz, Mx, My, Mz] (6 columns); "
                             f"got {wrenches.shape[1]} feature(s)")
        self.normalizers_ = fit_normalizers(wrenches)
        self.svc_ = SVC(kernel="rbf", gamma=self.gamma, C=self.C, class_weight=self.class_weight)
        self.svc_.fit(wrench_features(wrenches, self.normalizers_), labels)
        self.classes_ = self.svc_.classes_
        return self

    def _features(self, X: ArrayLike) -> FloatArray:
        check_is_fitted(self)
        X = validate_data(self, X, dtype=np.float64, reset=False)
        return wrench_features(X, self.normalizers_)

    def predict(self, X: ArrayLike) -> NDArray:
        """Labels for wrenches (N, 6)."""
        features = self._features(X)
        return self.svc_.predict(features)

    def decision_function(self, X: ArrayLike) -> FloatArray:
        """SVM decision values (N,) (binary: > 0 means ``classes_[1]``)."""
        features = self._features(X)
        return self.svc_.decision_function(features)

    def fast_gate(self) -> FastContactGate:
        """The allocation-light single-wrench decision path (see :class:`FastContactGate`)."""
        return FastContactGate(self)


class FastContactGate:
    """Single-wrench decision without scikit-learn's per-call validation.

    ``decision = sum_i a_i exp(-gamma |v_i - x|^2) + b`` over the support vectors v_i, computed
    as ``exp(-gamma |x|^2) * sum_i a'_i exp(2 gamma v_i . x) + b`` with ``a'_i = a_i
    exp(-gamma |v_i|^2)`` precomputed: three numpy calls per wrench. When ``2 gamma v_i . x``
    could overflow (a wrench far outside the training range) the direct form is used.

    Only for binary models (the gate); identical labels to ``SVC.predict``.
    """

    def __init__(self, model: ContactClassifier) -> None:
        check_is_fitted(model)
        svc = model.svc_
        if len(model.classes_) != 2:
            raise ValueError(f"the fast gate needs a binary model, this one has classes {list(model.classes_)}")
        self.gamma = float(svc._gamma)
        self.support_vectors = np.ascontiguousarray(svc.support_vectors_, dtype=np.float64)
        self.dual_coef = np.ascontiguousarray(svc.dual_coef_[0], dtype=np.float64)
        self.intercept = float(svc.intercept_[0])
        self.classes = tuple(model.classes_.tolist())
        nfx, nfy, nmx, nmy = (float(v) for v in model.normalizers_)
        self._inverse = (1.0 / nfx, 1.0 / nfy, 1.0 / nmx, 1.0 / nmy)
        self._scaled_vectors = np.ascontiguousarray((2.0 * self.gamma) * self.support_vectors)
        self._weights = self.dual_coef * np.exp(-self.gamma * np.sum(self.support_vectors**2, axis=1))
        self._max_norm = float(np.max(np.linalg.norm(self.support_vectors, axis=1)))
        assert NORMALISED_COMPONENTS == (0, 1, 3, 4)

    def decision(self, wrench: Wrench) -> float:
        """SVM decision value for one wrench ``[Fx, Fy, Fz, Mx, My, Mz]`` (> 0: ``classes[1]``)."""
        fx, fy, _, mx, my, _ = wrench
        ifx, ify, imx, imy = self._inverse
        a = fx * ifx
        b = fy * ify
        c = mx * imx
        d = my * imy
        x0 = a * a + b * b
        x1 = c * c + d * d
        gamma = self.gamma
        norm_sq = x0 * x0 + x1 * x1
        if 2.0 * gamma * self._max_norm * math.sqrt(norm_sq) > 600.0:
            diff = self.support_vectors - np.array((x0, x1))
            return float(self.dual_coef @ np.exp(-gamma * np.einsum("ij,ij->i", diff, diff))) + self.intercept
        kernel = np.exp(self._scaled_vectors @ np.array((x0, x1)))
        return math.exp(-gamma * norm_sq) * float(self._weights @ kernel) + self.intercept

    def __call__(self, wrench: Wrench) -> int:
        """The label for one wrench: ``classes[1]`` when the decision is > 0, else ``classes[0]``."""
        return self.classes[1] if self.decision(wrench) > 0.0 else self.classes[0]

    def advance(self, wrench: Wrench) -> bool:
        """True when the label is :data:`ADVANCE` (1)."""
        return self(wrench) == ADVANCE
