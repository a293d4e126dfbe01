"""Navigation: grid search and (later) costmaps, planners and path followers."""

from __future__ import annotations

from amrdock.navigation.gridpath import shortest_path_length

__all__ = ["shortest_path_length"]
