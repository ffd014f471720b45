"""The insertion gate: eq. (8) features of the wrench, an RBF SVM, a fast single-wrench path.

The names below are loaded on first use (PEP 562): the classifier and its model files need
scikit-learn and skops, about 1.3 s of imports that a command which never touches the gate
(``validate`` of a mock mission, ``--help``) should not pay.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from perception.contact.features import ADVANCE, JAMMED, fit_normalizers, wrench_features

if TYPE_CHECKING:
    from perception.contact.classifier import ContactClassifier, FastContactGate
    from perception.contact.model_io import TRUSTED_TYPES, load_contact_model, save_contact_model
    from perception.contact.training import (
        TrainingReport,
        load_contact_csv,
        save_contact_csv,
        train_contact_classifier,
        train_contact_csv,
    )

_LAZY = {
    "ContactClassifier": "classifier", "FastContactGate": "classifier",
    "TRUSTED_TYPES": "model_io", "load_contact_model": "model_io", "save_contact_model": "model_io",
    "TrainingReport": "training", "load_contact_csv": "training", "save_contact_csv": "training",
    "train_contact_classifier": "training", "train_contact_csv": "training",
}


def __getattr__(name: str) -> Any:
    """Import the submodule that defines ``name`` on first use."""
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'perception.contact' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"perception.contact.{module}"), name)
    globals()[name] = value
    return value


__all__ = [
    "ADVANCE",
    "JAMMED",
    "TRUSTED_TYPES",
    "ContactClassifier",
    "FastContactGate",
    "TrainingReport",
    "fit_normalizers",
    "load_contact_csv",
    "load_contact_model",
    "save_contact_csv",
    "save_contact_model",
    "train_contact_classifier",
    "train_contact_csv",
    "wrench_features",
]
