"""The errors and warnings of robot loading: :class:`RobotError` (a robot that cannot be simulated)
and :class:`ValidationWarning` (physically doubtful but simulable data)."""

from __future__ import annotations


class RobotError(ValueError):
    """A robot description that cannot be simulated; the message names the problem and the fix.

    Always one line: line breaks (a link named across two lines, say) become spaces."""

    def __init__(self, message: object = "") -> None:
        super().__init__(" ".join(str(message).splitlines()))


class ValidationWarning(UserWarning):
    """A remark of the URDF validation: physically doubtful but simulable data (also in
    :attr:`Robot.warnings`)."""
