"""tiqf: translation-invariant quaternion filter, closed-form Gaussian divergences and pose metrics.

Pure numpy/scipy (no MuJoCo, no trimesh): quaternions (w, x, y, z), poses [x, y, z, qw, qx, qy, qz],
transforms 4x4 T_world_object, SI units.
"""

from tiqf import divergences, measurement, metrics, quaternion
from tiqf.filter import TIQF, rho_from_noise

__all__ = ["TIQF", "divergences", "measurement", "metrics", "quaternion", "rho_from_noise"]
