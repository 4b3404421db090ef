"""egm: Enhanced GMapping 2D SLAM and navigation (Rust core, Python face)."""

from egm_py import _egm
from egm_py._egm import EgmFormatError, LaserLog, Slam, evaluate_relations, slam_presets
from egm_py.logs import open_log, read_bag

__version__ = _egm.__version__
__all__ = [
    "EgmFormatError",
    "LaserLog",
    "Slam",
    "__version__",
    "evaluate_relations",
    "open_log",
    "read_bag",
    "slam_presets",
]
