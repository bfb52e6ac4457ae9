"""tiqf: translation-invariant quaternion filter, closed-form Gaussian divergences and pose metrics.

Pure numpy/scipy (no MuJoCo, no trimesh): quaternions (w, x, y, z), poses [x, y, z, qw, qx, qy, qz],
transforms 4x4 T_world_object, SI units.
"""

from tiqf import divergences, kalman, measurement, metrics, nearest, quaternion, registration
from tiqf.filter import TIQF, rho_from_noise

__all__ = [
    "TIQF",
    "divergences",
    "kalman",
    "measurement",
    "metrics",
    "nearest",
    "quaternion",
    "registration",
    "rho_from_noise",
]
