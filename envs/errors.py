"""The one error type for bad user input, shared by every package.

A :class:`InputError` names the file, the field and the reason; the CLI prints ``str(err)`` as one line and
exits with code 2, without a traceback. Raise it for anything a user can fix (a YAML file, a checkpoint, a
dataset folder, a command-line value); let programming errors raise normally.
"""

from __future__ import annotations


class InputError(Exception):
    """Bad user input: ``FILE: FIELD: REASON``.

    :param reason: what is wrong, e.g. ``"must be >= 0 (got -5)"``
    :param file: the file (or other source, e.g. ``"--policy"``) the input came from
    :param field: dotted path of the offending field, e.g. ``"scenarios[3].actors[0].gap_m"``
    """

    def __init__(self, reason: str, *, file: str | None = None, field: str | None = None) -> None:
        self.reason = reason
        self.file = file
        self.field = field
        super().__init__(str(self))

    def __str__(self) -> str:
        return ": ".join(part for part in (self.file, self.field, self.reason) if part)
