"""Robot loading: a URDF file or a stock robot into a Pinocchio model (the constant description).

The first link of the data flow robot -> dynamics -> factorization -> controller -> simulator.

* :func:`load_robot` takes a URDF path or the name of a fixed-base robot of example-robot-data
  (``"ur5"``, ``"panda"``, ...), optionally freezes some joints (``lock``), checks the model
  and returns a :class:`Robot`.
* :func:`validate_urdf` checks a URDF file before Pinocchio sees it (on the XML with lxml: every
  number, the tree, xacro left unexpanded, limits; then yourdfpy for required elements) and
  raises :class:`RobotError` with a one-line message naming the file, the element and the fix;
  physically doubtful but simulable data give warnings. :func:`check_input_file` refuses a
  directory, a device, a FIFO or a huge file before reading it.
* :func:`check_mass_matrix` checks that M is regular, each LDLᵀ pivot on its own joint's scale.
* :func:`is_paper_arm` recognizes the paper's arm by its content (masses, inertias, placements).
* :func:`check_configuration` checks joint coordinates (``--start``, ``--goal``) against the limits.
* :func:`list_stock_robots` lists the fixed-base robots of example-robot-data, from their URDF
  files only (no meshes are loaded), so it is quick.

One module per concern, each importing only those above it:

* :mod:`~gvc_pin.robot.errors`: :class:`RobotError`, :class:`ValidationWarning`;
* :mod:`~gvc_pin.robot.capture`: the C-level output of Pinocchio's parsers, captured;
* :mod:`~gvc_pin.robot.checks`: the URDF file, the mass matrix and joint coordinates checked;
* :mod:`~gvc_pin.robot.stock`: robots known by name (example-robot-data's, gvc-pin's own);
* :mod:`~gvc_pin.robot.paper`: the paper's arm recognized;
* :mod:`~gvc_pin.robot.load`: :func:`load_robot` and :class:`Robot`.
"""

from __future__ import annotations

from .checks import (
    ABSURD_ANGLE,
    ABSURD_LENGTH,
    JOINT_TYPES,
    MASS_IMPLAUSIBLE,
    MAX_FILE_BYTES,
    MOMENT_IMPLAUSIBLE,
    MOVABLE_JOINT_TYPES,
    TINY,
    check_configuration,
    check_input_file,
    check_mass_matrix,
    joint_of_velocity,
    validate_urdf,
)
from .errors import RobotError, ValidationWarning
from .load import GRAVITY, Robot, load_robot
from .load import _load_file as _load_file  # tests load a file without its checks
from .paper import is_paper_arm
from .stock import PACKAGED, PAPER_ARM_URDF, StockRobot, list_packaged_robots, list_stock_robots

__all__ = [
    "ABSURD_ANGLE",
    "ABSURD_LENGTH",
    "GRAVITY",
    "JOINT_TYPES",
    "MASS_IMPLAUSIBLE",
    "MAX_FILE_BYTES",
    "MOMENT_IMPLAUSIBLE",
    "MOVABLE_JOINT_TYPES",
    "PACKAGED",
    "PAPER_ARM_URDF",
    "TINY",
    "Robot",
    "RobotError",
    "StockRobot",
    "ValidationWarning",
    "check_configuration",
    "check_input_file",
    "check_mass_matrix",
    "is_paper_arm",
    "joint_of_velocity",
    "list_packaged_robots",
    "list_stock_robots",
    "load_robot",
    "validate_urdf",
]
