"""hrcplan: human-aware motion planning for a robot arm sharing a workstation with a person."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("hrcplan")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0"
