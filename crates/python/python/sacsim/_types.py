"""Type aliases shared by the package's modules."""

from __future__ import annotations

import os
from typing import Any, Union

import numpy as np
import numpy.typing as npt

#: A float64 array: observations, actions, rewards.
FloatArray = npt.NDArray[np.float64]
#: Any numpy array (Gymnasium's ``ArrayType`` of vector envs).
AnyArray = npt.NDArray[Any]
#: A path given as a string or a path object.
PathLike = Union[str, "os.PathLike[str]"]
