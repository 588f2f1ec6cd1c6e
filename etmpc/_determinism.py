"""One place that pins the thread counts of the numerical libraries.

A floating-point result can depend on how many threads computed it: a BLAS
kernel splits a product into blocks per thread and adds the blocks in another
order, so the last bits move. A run then gives other bytes in the notebook's
kernel (BLAS on all cores) than in a joblib or dask worker (loky limits its
workers to one thread), and the *assignment* of runs to processes, which
depends on batch sizes and timing, decides the result. :func:`pin_threads`
removes that freedom: every process that imports :mod:`etmpc` (the notebook
kernel, joblib/loky and dask workers, pytest-xdist workers) computes with the
same number of BLAS/OpenMP threads, by default one.

``import etmpc`` calls :func:`pin_threads` once. It

* sets ``OMP_NUM_THREADS``, ``OPENBLAS_NUM_THREADS``, ``MKL_NUM_THREADS``,
  ``BLIS_NUM_THREADS``, ``VECLIB_MAXIMUM_THREADS`` and ``NUMEXPR_NUM_THREADS``
  in ``os.environ``, so libraries loaded later (SciPy's own OpenBLAS, CasADi's
  plug-ins, child processes) start with that count, and
* limits the libraries already loaded (NumPy's OpenBLAS) with
  :func:`threadpoolctl.threadpool_limits`.

The count is ``ETMPC_THREADS`` from the environment when it is set (a positive
integer), else 1. Pinning the threads makes a result independent of *where* it
ran on one machine; it cannot make it independent of the CPU (OpenBLAS picks
its kernels by CPU: ``threadpoolctl.threadpool_info()`` names the one in use).
That is why the book never prints a quantity at rounding level (see
:mod:`etmpc.report`).
"""

from __future__ import annotations

import os

__all__ = ["THREAD_VARIABLES", "pin_threads", "pinned_threads", "thread_info"]

THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "BLIS_NUM_THREADS",
                    "VECLIB_MAXIMUM_THREADS", "NUMEXPR_NUM_THREADS")
"""The environment variables that :func:`pin_threads` sets."""

_ENV = "ETMPC_THREADS"


def pinned_threads() -> int:
    """The thread count that :func:`pin_threads` applies: ``ETMPC_THREADS`` if set, else 1.

    Raises
    ------
    ValueError
        If ``ETMPC_THREADS`` is set to something other than a positive integer.

    Examples
    --------
    >>> pinned_threads() >= 1
    True
    """
    raw = os.environ.get(_ENV, "").strip()
    if not raw:
        return 1
    try:
        n = int(raw)
    except ValueError:
        n = 0
    if n < 1:
        raise ValueError(f"the environment variable {_ENV} must be a positive integer (the BLAS/OpenMP threads "
                         f"of every etmpc process), got {raw!r}: unset it for the default 1")
    return n


def pin_threads(n: int | None = None) -> int:
    """Pin the BLAS/OpenMP threads of this process (and of the processes it starts) to ``n``.

    Parameters
    ----------
    n : int, optional
        The thread count; default :func:`pinned_threads` (``ETMPC_THREADS`` or 1).

    Returns
    -------
    int
        The count applied.

    Raises
    ------
    ValueError
        If ``n`` is not a positive integer.
    """
    if n is None:
        n = pinned_threads()
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ValueError(f"n must be a positive integer (threads), got {n!r}")
    for var in THREAD_VARIABLES:
        os.environ[var] = str(n)
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - pinned in requirements.txt; the variables still apply to new loads
        return n
    threadpool_limits(limits=n)
    return n


def thread_info() -> list[dict]:
    """The loaded BLAS/OpenMP libraries with their thread counts and kernels (``threadpoolctl``)."""
    from threadpoolctl import threadpool_info

    keep = ("internal_api", "num_threads", "architecture", "version")
    return [{k: d[k] for k in keep if k in d} for d in threadpool_info()]
