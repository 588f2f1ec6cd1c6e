"""Parametric sensitivity of a solved OCP: ``d u* / d x0`` (for Chapters 5 and 9).
"""

from __future__ import annotations

__all__: list[str] = []
