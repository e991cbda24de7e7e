"""hdsumo: highD recordings in SUMO for human-like driving research."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("hdsumo")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.0.0"
