"""A "schemes x cases" runner: every trigger scheme on every case, as a tidy table.
"""

from __future__ import annotations

__all__: list[str] = []
