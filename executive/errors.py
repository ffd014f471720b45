"""The executive's exceptions: one base, specific subclasses.

Every message says what was expected, what was found and, for mission files, where
(``path/to/file.yaml:LINE:COL``).
"""

from __future__ import annotations

from dataclasses import dataclass


class ChargehandError(Exception):
    """Base of every error the executive raises on purpose."""


@dataclass(frozen=True, order=True)
class Diagnostic:
    """One problem found in a mission file.

    Attributes:
        file: the file (or ``--set ...`` pseudo-file) the problem is in.
        line: 1-based line, 0 when unknown.
        col: 1-based column, 0 when unknown.
        message: what was expected and what was found.
    """

    file: str
    line: int
    col: int
    message: str

    def __str__(self) -> str:
        if self.line:
            return f"{self.file}:{self.line}:{self.col}: {self.message}"
        return f"{self.file}: {self.message}"


class MissionError(ChargehandError):
    """A mission file (or an override) is invalid. Carries every problem found."""

    def __init__(self, diagnostics: list[Diagnostic]) -> None:
        self.diagnostics = sorted(set(diagnostics))
        super().__init__("\n".join(str(d) for d in self.diagnostics))

    def __reduce__(self) -> tuple[type[MissionError], tuple[list[Diagnostic]]]:
        """Pickled with its diagnostics (a campaign's worker process sends it to the parent;
        the default would rebuild it from the message text, one character per problem)."""
        return (type(self), (self.diagnostics,))


class RegistryError(ChargehandError):
    """A skill, backend or command is unknown or failed to load."""


class SkillContractError(ChargehandError):
    """A skill class or a skill's return value breaks the skill contract."""


class BlackboardError(ChargehandError):
    """A skill touched a blackboard key it did not declare, or read a missing one."""


class RunError(ChargehandError):
    """The runner was used wrongly (e.g. stepped after the run ended)."""
