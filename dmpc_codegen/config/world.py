"""Schema section ``world:``: the simulated world's physics (wind, waves, sensors, ...).

Empty until the world issue fills it; it is already wired into :class:`~.root.Config`, so
adding its keys is a change of this file only (see the package docstring).
"""

from __future__ import annotations

from .fields import ConfigModel


class WorldParams(ConfigModel):
    """Physics of the simulated world the plants live in (none yet: the ideal models)."""
