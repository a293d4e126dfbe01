"""The project's single error tree.

Every error the library raises on purpose derives from :class:`AmrdockError`;
third-party exceptions are translated in the one module that calls the library.
"""

from __future__ import annotations

__all__ = ["AmrdockError", "BagError", "ConfigError", "RecordingError", "ScenarioError", "SimError"]


class AmrdockError(Exception):
    """Base of every error amrdock raises on purpose."""


class ConfigError(AmrdockError):
    """A configuration or scenario file is missing or breaks a rule.

    The message always names the file, the dotted key and the rule broken, as
    ``file.yaml: amcl.ros__parameters.alpha1: must be >= 0 (got -1)``.
    """

    def __init__(self, file: str, key: str, rule: str) -> None:
        self.file = file
        self.key = key
        self.rule = rule
        where = f"{file}: {key}" if key else file
        super().__init__(f"{where}: {rule}")


class ScenarioError(ConfigError):
    """A scenario file is valid YAML but describes an impossible world."""


class SimError(AmrdockError):
    """The simulator could not build or step a scene."""


class RecordingError(AmrdockError):
    """A recording could not be written."""


class BagError(AmrdockError):
    """A bag could not be read (missing, not rosbag2, unknown topic or type)."""
