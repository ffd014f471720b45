"""The insertion gate: eq. (8) features of the wrench, an RBF SVM, a fast single-wrench path."""

from perception.contact.classifier import ADVANCE, JAMMED, ContactClassifier, FastContactGate
from perception.contact.features import fit_normalizers, wrench_features
from perception.contact.model_io import TRUSTED_TYPES, load_contact_model, save_contact_model
from perception.contact.training import (
    TrainingReport,
    load_contact_csv,
    save_contact_csv,
    train_contact_classifier,
    train_contact_csv,
)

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
