"""What every perception command shares: exit codes and turning errors into one-line messages."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import TextIO

import cv2

from perception.errors import (
    BoardNotFound,
    CalibrationError,
    DetectorUnavailable,
    FileFormatError,
    InvalidInput,
    ModelFileError,
    PerceptionError,
    TagNotFound,
)

EXIT_OK = 0  #: the operation succeeded
EXIT_FAILED = 1  #: the operation ran and failed (tag not found, calibration not computable)
EXIT_INVALID = 2  #: invalid input (missing/unreadable file, bad YAML, wrong board size, bad option)

INVALID_INPUT_ERRORS = (FileFormatError, InvalidInput, ModelFileError, DetectorUnavailable, BoardNotFound)


def check_output_path(path: Path | None, option: str) -> None:
    """Refuse, before any work, an output file that cannot be written: its folder is missing
    or not writable, or it names a folder.

    Raises:
        InvalidInput: naming the option and the path.
    """
    if path is None:
        return
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise InvalidInput(f"{option} {path}: is a folder, expected a file name")
    if not folder.is_dir():
        raise InvalidInput(f"{option} {path}: cannot write there: folder {folder} does not exist")
    if not os.access(folder, os.W_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise InvalidInput(f"{option} {path}: cannot write there: permission denied")


class PerceptionCommand:
    """Base of the perception commands: ``run`` calls :meth:`execute` and maps errors to exit codes.

    Subclasses set ``name``, ``help``, ``description`` and implement ``configure`` and
    ``execute(args) -> int``. Errors become one line on stderr, never a traceback:
    invalid input -> 2, a failed operation (tag not found, calibration error) -> 1.
    """

    name = ""
    help = ""
    description = ""

    def __init__(self, stdout: TextIO | None = None, stderr: TextIO | None = None) -> None:
        self._stdout = stdout
        self._stderr = stderr

    @property
    def out(self) -> TextIO:
        return self._stdout if self._stdout is not None else sys.stdout

    @property
    def err(self) -> TextIO:
        return self._stderr if self._stderr is not None else sys.stderr

    def configure(self, parser: argparse.ArgumentParser) -> None:
        raise NotImplementedError

    def execute(self, args: argparse.Namespace) -> int:
        raise NotImplementedError

    def run(self, args: argparse.Namespace) -> int:
        try:
            return self.execute(args)
        except INVALID_INPUT_ERRORS as error:
            self.fail(f"invalid input: {error}")
            return EXIT_INVALID
        except (TagNotFound, CalibrationError) as error:
            self.fail(str(error))
            return EXIT_FAILED
        except PerceptionError as error:
            self.fail(str(error))
            return EXIT_FAILED
        except OSError as error:
            self.fail(f"invalid input: {error.filename or ''}: {error.strerror or error}")
            return EXIT_INVALID
        except cv2.error as error:  # an OpenCV failure on unusual input: report, do not crash
            self.fail(f"OpenCV failed: {str(error).strip().splitlines()[-1]}")
            return EXIT_FAILED

    def fail(self, message: str) -> None:
        """One line on stderr, prefixed with the command name."""
        print(f"chargehand {self.name}: {' '.join(message.split())}", file=self.err)
