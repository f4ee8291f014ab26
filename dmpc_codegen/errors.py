"""Exception types of dmpc-codegen.

Every error a user can cause derives from :class:`DmpcError`; the CLI turns it into a
one-line message and exit status 2.
"""


class DmpcError(Exception):
    """Base class of all errors raised by dmpc-codegen on bad input or failed work."""


class ConfigError(DmpcError):
    """A configuration file is missing, malformed or violates the schema.

    The message starts with the key path (``safety.d_s: ...``) or the file name.
    """


class OptionError(DmpcError):
    """A value given for a named option of a caller's spec (not a config key) is refused.

    ``option`` is the field's name (``start_timeout_s``) and the message ``option: reason``;
    the CLI shows it under the flag that sets the field (``--start-timeout: reason``).
    """

    def __init__(self, option: str, reason: str):
        super().__init__(f"{option}: {reason}")
        self.option = option
        self.reason = reason


class ProblemError(DmpcError):
    """A problem was requested with invalid arguments (unknown name, horizon < 2, ...)."""


class ThetaError(DmpcError):
    """A parameter vector θ (or one of its named fields) has the wrong size or values."""


class SolverError(DmpcError):
    """A solver backend could not be set up or was used incorrectly."""


class CodegenError(DmpcError):
    """Generating or compiling an embedded solver failed.

    The message names the failed step and quotes the compiler's error lines; ``output`` holds
    the full text the tool printed (also saved in the build log named in the message).
    """

    def __init__(self, message: str, output: str = ""):
        super().__init__(message)
        self.output = output


class ManifestMismatchError(DmpcError):
    """A generated solver folder is missing, incomplete or was generated for another problem,
    horizon, config or solver settings than the one requested."""


class ArtifactError(ManifestMismatchError):
    """A built file of a generated solver folder (its Python extension, static library or C
    test program) is missing or differs from the size and SHA-256 its manifest records:
    truncated, overwritten (e.g. by another solver's build) or rebuilt outside ``generate``.
    The message names the folder and the ``generate --force`` command that repairs it."""


class OutputFolderError(CodegenError):
    """``generate`` may not write into a folder: it does not own it (no marker file), another
    ``generate`` holds its lock, or the folder is otherwise unusable."""


class WorldError(DmpcError):
    """The simulated world left the finite numbers during a run (its physics diverged).

    The message starts with ``world:`` and names the vehicle and the time."""
