"""A sample-and-hold loop for a continuous-time plant, with dense event location.
"""

from __future__ import annotations

__all__: list[str] = []
