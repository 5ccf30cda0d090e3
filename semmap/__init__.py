"""semmap: incremental semantic mapping with unsupervised on-line learning."""
from ._version import __version__
from .config import CONFIGS, Config, get_config
from .exceptions import InputError, ModelFileError, NotFittedError

__all__ = ["__version__", "CONFIGS", "Config", "get_config", "InputError", "ModelFileError", "NotFittedError"]
