"""egm: Enhanced GMapping 2D SLAM and navigation (Rust core, Python face)."""

from egm_py import _egm
from egm_py._egm import EgmFormatError

__version__ = _egm.__version__
__all__ = ["EgmFormatError", "__version__"]
