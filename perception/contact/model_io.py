"""Contact-model files: skops (no pickle), loaded only when every type in them is trusted.

:func:`load_contact_model` first lists the file's types with ``skops.io.get_untrusted_types``
and refuses any that is not in :data:`TRUSTED_TYPES` (skops's own defaults, numpy arrays and
scikit-learn's SVC among them, are trusted by skops itself); then it loads with that explicit
list and checks that the object is a fitted :class:`ContactClassifier`.
"""

from __future__ import annotations

import zipfile
from pathlib import Path

import skops.io as sio

from perception.contact.classifier import ContactClassifier
from perception.errors import ModelFileError

#: types beyond skops's defaults that a contact-model file may contain
TRUSTED_TYPES: tuple[str, ...] = ("perception.contact.classifier.ContactClassifier",)


def save_contact_model(path: str | Path, model: ContactClassifier) -> None:
    """Write a fitted model with ``skops.io.dump``.

    Raises:
        ModelFileError: ``model`` is not a fitted :class:`ContactClassifier`.
    """
    if not isinstance(model, ContactClassifier) or not hasattr(model, "svc_"):
        raise ModelFileError(f"expected a fitted ContactClassifier, got {type(model).__name__}")
    sio.dump(model, Path(path))


def load_contact_model(path: str | Path) -> ContactClassifier:
    """Read a model written by :func:`save_contact_model`.

    Raises:
        ModelFileError: missing or unreadable file, untrusted types (listed), or another kind of
            object than a fitted ContactClassifier.
    """
    file = Path(path)
    if not file.is_file():
        raise ModelFileError(f"{file}: model file not found")
    if not zipfile.is_zipfile(file):
        raise ModelFileError(f"{file}: not a skops model file (expected a zip archive written by skops.io.dump)")
    try:
        untrusted = sio.get_untrusted_types(file=file)
    except Exception as error:  # skops raises several kinds on corrupt archives
        raise ModelFileError(f"{file}: unreadable skops file ({type(error).__name__}: {error})") from error
    unexpected = sorted(set(untrusted) - set(TRUSTED_TYPES))
    if unexpected:
        raise ModelFileError(
            f"{file}: refusing to load: it contains types that are not trusted for a contact model: "
            f"{', '.join(unexpected)} (trusted beyond skops defaults: {', '.join(TRUSTED_TYPES)})"
        )
    try:
        model = sio.load(file, trusted=list(TRUSTED_TYPES))
    except Exception as error:
        raise ModelFileError(f"{file}: could not load ({type(error).__name__}: {error})") from error
    if not isinstance(model, ContactClassifier):
        raise ModelFileError(f"{file}: expected a ContactClassifier, found a {type(model).__module__}.{type(model).__name__}")
    if not hasattr(model, "svc_") or not hasattr(model, "normalizers_"):
        raise ModelFileError(f"{file}: the ContactClassifier in it is not fitted")
    return model
