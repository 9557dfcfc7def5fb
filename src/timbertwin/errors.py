"""The one error hierarchy of timbertwin.

Every error a user can meet is a :class:`TimbertwinError`; the subclasses say which
part of the pipeline refused. Messages say what was wrong and what is allowed.
"""

from __future__ import annotations


class TimbertwinError(Exception):
    """Root of every error raised on purpose by timbertwin."""


class ConfigurationError(TimbertwinError, ValueError):
    """A parameter or input value is outside what the function accepts."""


class DemonstrationError(TimbertwinError, ValueError):
    """A demonstration (eqs. 1-2) is malformed: shapes, time, quaternions, files."""


class DemonstrationFileError(DemonstrationError):
    """A demonstration file cannot be read; the message names file, line/column, problem."""


class SkillError(TimbertwinError, ValueError):
    """A DMP skill cannot be learned, rolled out, modulated or deserialised."""


class DesignError(TimbertwinError, ValueError):
    """A truss, stud, joint or assembly plan is refused (names the stud or joint)."""


class UnreachableError(TimbertwinError):
    """A pose cannot be reached by the robot (no IK solution, joint limits, workspace)."""


class RobotError(TimbertwinError):
    """A robot backend failed or refused a command."""


class NotSupportedError(RobotError):
    """The robot backend does not offer this optional capability (the message names it)."""


class ProtectiveStopError(RobotError):
    """The robot entered a protective stop (wrench or joint limit exceeded)."""


class StoreError(TimbertwinError):
    """The database cannot be opened, migrated, read or written."""


__all__ = [
    "ConfigurationError",
    "DemonstrationError",
    "DemonstrationFileError",
    "DesignError",
    "NotSupportedError",
    "ProtectiveStopError",
    "RobotError",
    "SkillError",
    "StoreError",
    "TimbertwinError",
    "UnreachableError",
]
