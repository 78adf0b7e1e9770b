"""The exceptions lbssd raises (re-exported by :mod:`lbssd`).

Each derives from :class:`LbssdError` and from the built-in exception Python users expect for
that kind of problem, so ``except ValueError`` and ``except OSError`` keep working. Messages are
the ones the ``lbssd`` command line prints after ``lbssd: error:`` (file, line or array, what was
wrong).
"""

from __future__ import annotations


class LbssdError(Exception):
    """Base class of every lbssd exception."""


class ArrayError(LbssdError, TypeError, ValueError):
    """An input array is unusable: not a NumPy array, wrong dtype, wrong shape, not
    C-contiguous, or holding NaN/infinite values. A ``TypeError`` and a ``ValueError``."""


class MeshError(LbssdError, ValueError):
    """A mesh is invalid: a parse error (file and line), a face index out of range, a
    non-finite coordinate, no faces, zero area."""


class FileError(LbssdError, OSError):
    """A file could not be read or written (``errno`` and ``filename`` are set when known).

    ``str()`` is the command line's message (it names the file and the OS's reason), not
    ``OSError``'s ``[Errno N] strerror: filename`` form, which would print ``None`` here since the
    message is the only constructor argument."""

    def __str__(self) -> str:
        if len(self.args) == 1 and isinstance(self.args[0], str):
            return self.args[0]
        return super().__str__()


class ModelError(LbssdError, ValueError):
    """A model file is not a valid ``.lbssd`` model (bad magic, truncated, checksum, …)."""


class EigenError(LbssdError, ArithmeticError):
    """The eigensolver failed (not converged, residual or orthogonality check failed, bad k)."""


class CodesError(LbssdError, ValueError):
    """Encoding or matching failed (too few eigenpairs for the model, mismatched widths)."""


class GeodesicError(LbssdError, ValueError):
    """Heat-method geodesics failed (a source out of range, a failed factorisation)."""


class DatasetError(LbssdError, ValueError):
    """A training data set or collection is unusable (missing meshes, bad manifest line)."""


__all__ = [
    "LbssdError",
    "ArrayError",
    "MeshError",
    "FileError",
    "ModelError",
    "EigenError",
    "CodesError",
    "GeodesicError",
    "DatasetError",
]
