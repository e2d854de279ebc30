"""Moved to :mod:`ums_control.bag` (see CHANGELOG.md); kept for the paths documented before.

``from ums_control.bagio import read_parameters, recover_mcap, BagWriter, ...`` keeps
working (every name of :data:`ums_control.bag.__all__`); new code imports
:mod:`ums_control.bag`.
"""

from . import bag as _bag
from .bag import *  # noqa: F403 - the shim is the package's public names, nothing else

__all__ = list(_bag.__all__)
