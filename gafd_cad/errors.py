"""The exception tree of gafd-cad and the one place that maps it to exit codes.

Every failure a user can cause (a bad file, a bad gripper file, a part the gripper
cannot hold) is a :class:`GafdError` subclass whose message is one line naming the
problem and the fix.  The CLI prints that line and exits with :attr:`GafdError.exit_code`;
anything else is an internal error (exit code 1).
"""

from __future__ import annotations

import enum


class ExitCode(enum.IntEnum):
    """Documented process exit codes (README, "Exit codes")."""

    OK = 0
    INTERNAL = 1  #: unexpected internal error (a bug: please report it)
    USAGE = 2  #: bad command line (argparse)
    INPUT = 3  #: part file missing, unreadable, not STEP, empty
    GEOMETRY = 4  #: the part is not a usable solid (open, invalid, several solids, zero volume, too big)
    CONFIG = 5  #: gripper or materials file malformed, unknown material
    NO_GRASP = 6  #: no force-closure grasp exists for the contact model and options
    NO_DESIGN = 7  #: every grasp set tried was unreachable or clashed; rebuild: the rebuilt fingers clash
    PAYLOAD = 8  #: the gripper cannot hold the part (grip force or payload)
    OUTPUT = 9  #: output folder not writable, or holds an earlier result (use --force)
    TIMEOUT = 10  #: --timeout elapsed
    NOT_VERIFIED = 11  #: --require-verified and no clash-free design passed the verification
    CLUSTER = 12  #: batch --ray: Ray is not installed, or the local instance or the cluster could not be reached
    SERVE = 13  #: serve: the address cannot be listened on, or the data folder cannot be used


class GafdError(Exception):
    """Base of every error a user can act on."""

    exit_code: ExitCode = ExitCode.INTERNAL

    def __init__(self, message: str):
        # One line: the CLI prints str(error) as is.
        super().__init__(" ".join(str(message).split()))


class UsageError(GafdError):
    exit_code = ExitCode.USAGE


class InputError(GafdError):
    exit_code = ExitCode.INPUT


class GeometryError(GafdError):
    exit_code = ExitCode.GEOMETRY


class ConfigError(GafdError):
    exit_code = ExitCode.CONFIG


class NoForceClosure(GafdError):
    exit_code = ExitCode.NO_GRASP


class NoFeasibleDesign(GafdError):
    exit_code = ExitCode.NO_DESIGN


class RebuiltClash(GafdError):
    """``gafd-cad rebuild``: the fingers of an edited params.yaml clash (the folder holds them and
    the clash report)."""

    exit_code = ExitCode.NO_DESIGN


class PayloadError(GafdError):
    exit_code = ExitCode.PAYLOAD


class OutputError(GafdError):
    exit_code = ExitCode.OUTPUT


class NotVerified(GafdError):
    exit_code = ExitCode.NOT_VERIFIED


class ClusterError(GafdError):
    exit_code = ExitCode.CLUSTER


class TimeoutExpired(GafdError):
    exit_code = ExitCode.TIMEOUT


class OccError(GeometryError):
    """An OpenCascade operation failed (names the operation and its input)."""


class ServeError(GafdError):
    exit_code = ExitCode.SERVE
