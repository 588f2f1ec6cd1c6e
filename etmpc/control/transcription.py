"""The multiple-shooting transcription of the OCP (3.5a)-(3.5b), apart from any solver.
"""

from __future__ import annotations

__all__: list[str] = []
