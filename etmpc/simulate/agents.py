"""A multi-agent loop whose agents exchange their predictions, with every message counted.
"""

from __future__ import annotations

__all__: list[str] = []
