"""The project's own exception types.

Every error a user can cause (a bad file, a missing topic, a malformed corpus entry, an unknown word)
is raised as an ``AptkError`` subclass whose message says what was wrong, where, and what to do.
The command line prints the message and exits non-zero without a traceback.
"""

from __future__ import annotations


class AptkError(Exception):
    """Base class of errors a user can cause; ``str(err)`` is the whole message."""

    exit_code = 2


class ConfigError(AptkError):
    """A run configuration or command-line argument is invalid."""


class WorldSpecError(AptkError):
    """A world specification file is malformed."""


class IngestError(AptkError):
    """A log cannot be read or turned into a dataset."""


class DatasetError(AptkError):
    """A dataset directory is missing, malformed or of an unsupported version."""


class CorpusError(AptkError):
    """A corpus file is malformed or inconsistent."""


class ParseError(AptkError):
    """A sentence or a bracketed tree cannot be parsed."""


class ModelError(AptkError):
    """A trained model file is missing, malformed or incompatible."""


class PerceptionError(AptkError):
    """A detector, bank config or detector input is invalid."""


class OutputError(AptkError):
    """An output path cannot be written (a folder where a file goes, read-only, full disk, exists without --force)."""


class IntegrityError(ModelError):
    """A model or data file does not match the checksum its metadata records, or holds NaN/inf weights."""
