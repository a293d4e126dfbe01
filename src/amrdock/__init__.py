"""amrdock: precision approach-and-dock for omnidirectional AMRs.

Layers (imports point inward only): ``cli -> eval/sim -> runtime -> docking ->
control/navigation/localization/perception/scan -> geometry``. See
``ARCHITECTURE.md`` in the repository.
"""

from __future__ import annotations

__version__ = "0.1.0"

__all__ = ["__version__"]
