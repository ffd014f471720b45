"""Training the contact gate from recorded wrenches, with a cross-validated report.

CSV format (header required, ``#`` comment lines allowed; forces in N, moments in N m, the
environment's wrench on the tool in the TCP frame; label 1 = advance, 0 = jammed)::

    Fx,Fy,Fz,Mx,My,Mz,label
    2.1,-3.4,-18.0,0.21,0.35,0.01,1
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from sklearn.base import clone
from sklearn.metrics import confusion_matrix
from sklearn.model_selection import StratifiedGroupKFold, StratifiedKFold, cross_val_predict

from perception.boundedio import read_csv, short
from perception.contact.classifier import ContactClassifier
from perception.contact.features import WRENCH_COLUMNS, as_wrenches
from perception.errors import FileFormatError, InvalidInput
from perception.limits import MAX_CONTACT_SAMPLES

FloatArray = NDArray[np.float64]
CSV_COLUMNS = (*WRENCH_COLUMNS, "label")


@dataclass(frozen=True)
class TrainingReport:
    """Result of :func:`train_contact_classifier`.

    Attributes:
        model: the classifier refitted on all samples.
        samples: number of samples; class_counts: {label: count}.
        folds: cross-validation folds (stratified, shuffled with ``seed``).
        fold_accuracy: accuracy of each fold.
        cv_accuracy: accuracy of the pooled out-of-fold predictions.
        confusion: 2x2 out-of-fold confusion matrix, rows = true label (0, 1), columns =
            predicted label (0, 1).
        train_accuracy: accuracy of ``model`` on its own training data.
        support_vectors: number of support vectors of ``model``.
        grouped: True when the folds kept each group (e.g. one insertion episode) whole, so no
            fold is tested on samples correlated with its training samples.
        sample_cv_accuracy: with groups, the ungrouped stratified CV accuracy for comparison
            (optimistic: neighbouring samples of one episode land in different folds).
    """

    model: ContactClassifier
    samples: int
    class_counts: dict[int, int]
    folds: int
    fold_accuracy: list[float]
    cv_accuracy: float
    confusion: NDArray[np.int64]
    train_accuracy: float
    support_vectors: int
    grouped: bool = False
    sample_cv_accuracy: float | None = None

    def summary(self) -> str:
        """A human-readable report."""
        (tn, fp), (fn, tp) = self.confusion.tolist()
        folds = ", ".join(f"{a:.3f}" for a in self.fold_accuracy)
        return (
            f"samples: {self.samples} (label 0 jammed: {self.class_counts.get(0, 0)}, "
            f"label 1 advance: {self.class_counts.get(1, 0)})\n"
            f"{self.folds}-fold stratified CV accuracy{' (folds keep each episode whole)' if self.grouped else ''}: "
            f"{self.cv_accuracy:.3f} (folds: {folds})\n"
            + (f"  ungrouped stratified CV, for comparison (optimistic): {self.sample_cv_accuracy:.3f}\n"
               if self.sample_cv_accuracy is not None else "") +
            f"confusion (rows true 0/1, columns predicted 0/1): [[{tn}, {fp}], [{fn}, {tp}]]\n"
            f"  false 'advance' on jammed samples: {fp}; false 'jammed' on free samples: {fn}\n"
            f"training accuracy: {self.train_accuracy:.3f}; support vectors: {self.support_vectors}"
        )


def train_contact_classifier(
    wrenches: ArrayLike, labels: ArrayLike, sigma: float = 1.0, C: float = 1.0, folds: int = 5, seed: int = 0,
    class_weight: dict | str | None = None, groups: ArrayLike | None = None,
) -> TrainingReport:
    """Fit a :class:`ContactClassifier` and report stratified k-fold cross-validation.

    Args:
        wrenches: shape (N, 6) ``[Fx, Fy, Fz, Mx, My, Mz]``, N and N m.
        labels: shape (N,), 1 = advance, 0 = jammed.
        groups: optional shape (N,) group of each sample (e.g. its insertion episode): the
            folds then keep groups whole (``StratifiedGroupKFold``), the honest estimate for
            correlated samples.

    Raises:
        InvalidInput: shapes, labels other than 0/1, or fewer than ``folds`` samples of a label.
    """
    X = as_wrenches(wrenches)
    y = np.asarray(labels).reshape(-1)
    if len(y) != len(X):
        raise InvalidInput(f"{len(X)} wrenches but {len(y)} labels")
    if not np.all(np.isfinite(X)):
        raise InvalidInput("wrenches contain non-finite values")
    values = set(np.unique(y).tolist())
    if not values <= {0, 1}:
        raise InvalidInput(f"labels must be 0 (jammed) or 1 (advance), got {sorted(values)}")
    y = y.astype(np.int64)
    counts = {int(label): int((y == label).sum()) for label in (0, 1)}
    if min(counts.values()) < folds:
        raise InvalidInput(f"each label needs at least {folds} samples for {folds}-fold cross-validation, got {counts}")
    estimator = ContactClassifier(sigma=sigma, C=C, class_weight=class_weight)
    sample_splitter = StratifiedKFold(n_splits=folds, shuffle=True, random_state=seed)
    sample_cv = None
    if groups is not None:
        g = np.asarray(groups).reshape(-1)
        if len(g) != len(y):
            raise InvalidInput(f"{len(y)} labels but {len(g)} groups")
        splitter = StratifiedGroupKFold(n_splits=folds, shuffle=True, random_state=seed)
        predicted = cross_val_predict(clone(estimator), X, y, groups=g, cv=splitter)
        fold_accuracy = [float(np.mean(predicted[test] == y[test])) for _, test in splitter.split(X, y, g)]
        sample_cv = float(np.mean(cross_val_predict(clone(estimator), X, y, cv=sample_splitter) == y))
    else:
        predicted = cross_val_predict(clone(estimator), X, y, cv=sample_splitter)
        fold_accuracy = [float(np.mean(predicted[test] == y[test])) for _, test in sample_splitter.split(X, y)]
    model = clone(estimator).fit(X, y)
    return TrainingReport(
        model=model,
        samples=len(y),
        class_counts=counts,
        folds=folds,
        fold_accuracy=fold_accuracy,
        cv_accuracy=float(np.mean(predicted == y)),
        confusion=confusion_matrix(y, predicted, labels=[0, 1]),
        train_accuracy=float(model.score(X, y)),
        support_vectors=len(model.svc_.support_vectors_),
        grouped=groups is not None,
        sample_cv_accuracy=sample_cv,
    )


def train_contact_csv(path: str | Path, **options: Any) -> TrainingReport:
    """:func:`train_contact_classifier` on the samples of a CSV file (see the module docstring)."""
    wrenches, labels = load_contact_csv(path)
    return train_contact_classifier(wrenches, labels, **options)


def load_contact_csv(path: str | Path) -> tuple[FloatArray, NDArray[np.int64]]:
    """Wrenches (N, 6) and labels (N,) from a CSV file (see the module docstring).

    At most :data:`~perception.limits.MAX_CONTACT_SAMPLES` rows, each component a decimal
    number with ``|value| <=`` :data:`~perception.limits.MAX_ABS_VALUE` (N or N m), within the
    byte and line limits of :mod:`perception.limits`.

    Raises:
        FileFormatError: missing file or columns, a bad number or label, a limit passed; names
            the file, the line and the column.
    """
    table = read_csv(path, "contact data file", CSV_COLUMNS, MAX_CONTACT_SAMPLES)
    wrenches, labels = [], []
    for row in table.rows:
        wrenches.append([table.number(row, name) for name in WRENCH_COLUMNS])
        label = row.cells["label"]
        if label not in ("0", "1"):
            raise FileFormatError(f"{table.path}:{row.line}: column 'label': expected 0 (jammed) or 1 (advance), "
                                  f"got {short(label)}")
        labels.append(int(label))
    return np.array(wrenches, dtype=np.float64), np.array(labels, dtype=np.int64)


def save_contact_csv(path: str | Path, wrenches: ArrayLike, labels: ArrayLike) -> None:
    """Write wrenches (N, 6) and labels (N,) in the CSV format above."""
    X = as_wrenches(wrenches)
    y = np.asarray(labels).reshape(-1)
    lines = [",".join(CSV_COLUMNS)]
    lines += [",".join([*(f"{v:.6g}" for v in row), str(int(label))]) for row, label in zip(X, y)]
    Path(path).write_text("\n".join(lines) + "\n", encoding="utf-8")
