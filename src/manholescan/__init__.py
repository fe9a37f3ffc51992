"""manholescan: road manhole-cover inspection from depth-camera point clouds.

``manholescan.inspect(path)`` reads a cloud and returns an Inspection (``.report`` and ``.cloud``).
"""

from __future__ import annotations

from importlib import metadata as _metadata
from typing import TYPE_CHECKING, Any

from ._memory import keep_freed_memory
from .config import Config, load_config
from .errors import InputError, ManholescanError

if TYPE_CHECKING:
    from .frame import inspect_frame
    from .pipeline import inspect, inspect_cloud

try:
    __version__ = _metadata.version("manholescan")
except _metadata.PackageNotFoundError:  # running from a source tree without installing
    __version__ = "0.0.0+unknown"

__all__ = [
    "Config", "InputError", "ManholescanError", "__version__", "inspect", "inspect_cloud", "inspect_frame",
    "keep_freed_memory", "load_config",
]


def __getattr__(name: str) -> Any:
    """Import the pipeline on first use, so ``import manholescan`` and ``--help`` stay quick."""
    if name in ("inspect", "inspect_cloud"):
        from . import pipeline

        return getattr(pipeline, name)
    if name == "inspect_frame":
        from .frame import inspect_frame

        return inspect_frame
    raise AttributeError(f"module 'manholescan' has no attribute {name!r}")
