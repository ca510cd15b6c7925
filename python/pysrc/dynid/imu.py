"""IMU processing: orientation of one sensor from its gyroscope and accelerometer."""

from . import _native


def orientation(gyr, acc, rate, method="vqf", mag=None):
    """Orientation of one IMU, sensor to world (z up), as an N × 4 array of quaternions (w, x, y, z).

    ``gyr``: N × 3 rad/s; ``acc``: N × 3 m/s² (specific force); ``rate``: Hz; ``method``: ``vqf`` (offline VQF,
    the default), ``vqf-realtime``, ``madgwick`` or ``mahony``; ``mag``: N × 3 (any unit) or None. The same
    estimator as ``dynid imu orientation``.
    """
    import numpy as np

    gyr = np.ascontiguousarray(gyr, dtype=np.float64)
    acc = np.ascontiguousarray(acc, dtype=np.float64)
    if mag is not None:
        mag = np.ascontiguousarray(mag, dtype=np.float64)
    return _native.imu_orientation(gyr, acc, float(rate), method, mag)


__all__ = ["orientation"]
