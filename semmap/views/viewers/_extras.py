"""Optional packages of the viewers, imported only when an output is made."""
from __future__ import annotations

import importlib

from ...exceptions import InputError

#: What each optional module needs: (extra of semmap, what it is for).
_EXTRAS = {
    "foxglove": ("foxglove", "Foxglove output (MCAP and live) needs the foxglove-sdk package"),
    "rosbags": ("ros", "ROS 2 bag output needs the rosbags package"),
    "PIL": ("foxglove", "images in the MCAP need the pillow package"),
    "ruamel": ("ros", "ROS 2 bag output needs the rosbags package"),
}


def require(module: str):
    """Import ``module`` or raise an :class:`~semmap.InputError` naming the extra to install."""
    try:
        return importlib.import_module(module)
    except ImportError:
        top = module.split(".")[0]
        extra, what = _EXTRAS[top]
        raise InputError(f"{what}: pip install 'semmap[{extra}]'") from None
