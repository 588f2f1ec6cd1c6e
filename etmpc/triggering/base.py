"""The :class:`TriggerRule` protocol that every rule of :mod:`etmpc.triggering` follows.
"""

from __future__ import annotations

__all__: list[str] = []
