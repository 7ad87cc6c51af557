"""Rotations: unit quaternions (w, x, y, z) to rotation matrices (body -> world, columns are the
body axes in the world frame), batched over leading axes."""

from __future__ import annotations

import numpy as np


def rotmat_from_quat_wxyz(quat_wxyz) -> np.ndarray:
    """(..., 3, 3) rotation matrices (body -> world) of unit quaternions w, x, y, z."""
    q = np.asarray(quat_wxyz, dtype=np.float64)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )
