"""dynid: identification of human body inertial parameters from force plates and IMUs, without motion capture.

The engine is Rust (this package's ``dynid._native``); every call runs the same library code as the ``dynid``
command line, so both give the same numbers on the same inputs.

Conventions (the engine's): SI units; world z up; quaternions (w, x, y, z); wrenches ``fx fy fz mx my mz`` as
the ground's action on the body about the world origin; standard parameters per body ``m, mSx, mSy, mSz, XX, YY,
ZZ, YZ, XZ, XY`` (mass, first moments m·c, inertia about the body frame's origin) (``Model.parameter_names``).

Errors: a file that cannot be read or written raises ``OSError``; any other bad input ``ValueError`` (or
``TypeError`` for an argument of the wrong type), with the message the command line prints.
"""

from . import _native
from ._native import Database, Identification, Model, identify
from . import imu

__version__ = _native.__version__


class C3d:
    """A C3D file read by dynid's reader.

    ``points``: frames × points × 3 (m, lab frame, NaN where invalid); ``analog``: channels × samples (a view
    of ``analog_samples``, samples × channels); ``plates``: one dict per force plate with ``force``, ``moment``,
    ``cop`` and ``free_moment`` as samples × 3 in the lab frame; ``ground_wrench()``: the total ground-on-body
    wrench about the lab origin, ``(time, samples × 6)``.
    """

    __slots__ = ("_c3d",)

    def __init__(self, native):
        self._c3d = native

    @classmethod
    def read(cls, path):
        return cls(_native.C3d.read(path))

    @property
    def analog(self):
        """Analog data, channels × samples (a transposed view, no copy)."""
        return self._c3d.analog_samples.T

    def __getattr__(self, name):
        return getattr(self._c3d, name)

    def __repr__(self):
        return repr(self._c3d)


__all__ = ["C3d", "Database", "Identification", "Model", "identify", "imu", "__version__"]
