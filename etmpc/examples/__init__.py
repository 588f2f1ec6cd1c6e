"""Assembled examples of the thesis, ready for the notebooks (one module per example).

In the manner of do-mpc's ``template_model`` / ``template_mpc``: a notebook imports
a ready example instead of building it cell by cell.
"""

__all__: list[str] = []
