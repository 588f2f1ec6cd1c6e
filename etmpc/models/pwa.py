"""Piecewise-affine (PWA) systems (3.37) and the benchmark used for Section 3.5.

The model (3.37) is ``x+ = A_j x + B_j u + c_j`` for ``x in Omega_j``, the
regions ``Omega_j = {x : H_j x <= h_j}`` partitioning the state space. The
thesis gives no PWA example; :func:`bemporad_morari_pwa` is the standard
benchmark of Bemporad & Morari (1999).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._validation import as_array, as_matrix, as_vector, positive_scalar

__all__ = ["PWAExample", "PWASystem", "bemporad_morari_pwa"]


@dataclass(frozen=True)
class PWASystem:
    """A PWA system (3.37): ``x+ = A_j x + B_j u + c_j`` for ``x in Omega_j``.

    Parameters
    ----------
    A : (s, n, n) array_like
        State matrices of the ``s`` modes.
    B : (s, n, m) array_like
        Input matrices.
    H : sequence of s (r_j, n) array_like
        Region ``Omega_j = {x : H_j x <= h_j}`` (closed polyhedra; the number of
        rows may differ between regions).
    h : sequence of s (r_j,) array_like
    c : (s, n) array_like, optional
        Affine terms (zero if omitted; the thesis's (3.37) is linear).
    tol : float
        Absolute tolerance of the membership test ``H_j x <= h_j + tol`` (>= 0).

    All arrays must be real and finite (``ValueError`` naming the argument).

    Notes
    -----
    The regions are closed, so neighbouring regions share their boundary.
    :meth:`mode` gives a point on a shared boundary (within ``tol``) to the region
    of **lowest index**; :class:`PWAMPC` follows the same convention (see its
    ``boundary_eps``), so that predictions and :meth:`step` agree.
    """

    A: Any
    B: Any
    H: Any
    h: Any
    c: Any = None
    tol: float = 1e-9

    def __post_init__(self) -> None:
        A = as_array("A", self.A)
        if A.ndim != 3 or A.shape[1] != A.shape[2]:
            raise ValueError(f"A must have shape (s, n, n) (one square matrix per mode), got {A.shape}")
        s, n = A.shape[0], A.shape[1]
        B = as_array("B", self.B)
        if B.ndim == 2 and s == 1:
            B = B[None]
        if B.ndim != 3 or B.shape[:2] != (s, n):
            raise ValueError(f"B must have shape (s, n, m) = ({s}, {n}, m), got {B.shape}")
        c = np.zeros((s, n)) if self.c is None else as_array("c", self.c)
        if c.shape != (s, n):
            raise ValueError(f"c must have shape (s, n) = ({s}, {n}), got {c.shape}")
        if len(self.H) != s or len(self.h) != s:
            raise ValueError(f"H and h must list one region per mode: {s} modes, {len(self.H)} H, {len(self.h)} h")
        Hs, hs = [], []
        for j, (Hj, hj) in enumerate(zip(self.H, self.h)):
            Hj = as_matrix(f"H[{j}]", np.atleast_2d(as_array(f"H[{j}]", Hj)), (None, n))
            hj = as_vector(f"h[{j}]", hj)
            if hj.size != Hj.shape[0]:
                raise ValueError(f"region {j}: H[{j}] has {Hj.shape[0]} rows but h[{j}] has {hj.size} entries")
            if np.any(np.linalg.norm(Hj, axis=1) == 0):
                raise ValueError(f"H[{j}] has a zero row")
            Hs.append(Hj)
            hs.append(hj)
        object.__setattr__(self, "tol", positive_scalar("tol", self.tol, allow_zero=True))
        object.__setattr__(self, "A", A)
        object.__setattr__(self, "B", B)
        object.__setattr__(self, "c", c)
        object.__setattr__(self, "H", tuple(Hs))
        object.__setattr__(self, "h", tuple(hs))

    @property
    def s(self) -> int:
        """Number of modes."""
        return self.A.shape[0]

    @property
    def n(self) -> int:
        return self.A.shape[1]

    @property
    def m(self) -> int:
        return self.B.shape[2]

    def _x(self, x) -> np.ndarray:
        return as_vector("x", x, self.n)

    def contains(self, j: int, x) -> bool:
        """Whether ``x`` lies in the closed region ``Omega_j`` (within ``tol``)."""
        x = self._x(x)
        return bool(np.all(self.H[j] @ x <= self.h[j] + self.tol))

    def mode(self, x) -> int:
        """Index ``j`` of the region containing ``x``; boundary ties go to the lowest index.

        Raises
        ------
        ValueError
            Naming ``x``, if no region contains it.
        """
        x = self._x(x)
        for j in range(self.s):
            if np.all(self.H[j] @ x <= self.h[j] + self.tol):
                return j
        raise ValueError(f"x = {x.tolist()} lies in no region of the PWA system")

    def step(self, x, u) -> np.ndarray:
        """Nominal successor (3.37): ``A_j x + B_j u + c_j`` with ``j = mode(x)``."""
        x = self._x(x)
        u = as_vector("u", u, self.m)
        j = self.mode(x)
        return self.A[j] @ x + self.B[j] @ u + self.c[j]

    def rollout(self, x0, inputs) -> np.ndarray:
        """States ``x_0 = x0, ..., x_L`` under ``inputs`` (shape ``(L, m)``): shape ``(L+1, n)``."""
        x = self._x(x0)
        U = np.zeros((0, self.m)) if np.size(inputs) == 0 else as_vector("inputs", inputs).reshape(-1, self.m)
        X = [x]
        for u in U:
            X.append(self.step(X[-1], u))
        return np.array(X)

    def shared_facets(self) -> tuple[np.ndarray, ...]:
        """For each region, a mask of its rows lying on a facet of a lower-index region.

        Row ``a'x <= b`` of ``Omega_j`` is marked when some region ``l < j`` has a
        row ``a_l'x <= b_l`` with ``(a_l, b_l) = -t (a, b)``, ``t > 0`` (the same
        hyperplane, the other side). By the lowest-index tie rule the points of
        that hyperplane belong to ``Omega_l``, so the row is strict for ``Omega_j``.
        """
        def normalised(H, h):
            nrm = np.linalg.norm(H, axis=1)
            return np.hstack([H, h[:, None]]) / nrm[:, None]

        rows = [normalised(H, h) for H, h in zip(self.H, self.h)]
        masks = []
        for j in range(self.s):
            mask = np.zeros(rows[j].shape[0], dtype=bool)
            for l in range(j):
                d = np.abs(rows[j][:, None, :] + rows[l][None, :, :]).max(axis=2)
                mask |= np.any(d <= 1e-9, axis=1)
            masks.append(mask)
        return tuple(masks)


@dataclass(frozen=True)
class PWAExample:
    """A PWA example with its constraint boxes.

    Attributes
    ----------
    system : PWASystem
    u_bounds, x_bounds : (lower, upper)
        Input and state boxes (scalars broadcast).
    sources : dict
        Where each value comes from.
    """

    system: PWASystem
    u_bounds: tuple
    x_bounds: tuple
    sources: dict = field(default_factory=dict)

    def step(self, x, u) -> np.ndarray:
        """Nominal successor (:meth:`PWASystem.step`)."""
        return self.system.step(x, u)


def bemporad_morari_pwa() -> PWAExample:
    """The PWA benchmark of Bemporad & Morari (1999) (the thesis gives no PWA example).

    A. Bemporad and M. Morari, "Control of systems integrating logic, dynamics,
    and constraints", *Automatica* 35(3), 407-427, 1999:

    .. math::

        x^+ = 0.8 \\begin{bmatrix} \\cos a & -\\sin a \\\\ \\sin a & \\cos a \\end{bmatrix} x
        + \\begin{bmatrix} 0 \\\\ 1 \\end{bmatrix} u, \\qquad
        a = \\begin{cases} \\pi/3 & x_1 \\ge 0 \\\\ -\\pi/3 & x_1 < 0 \\end{cases}

    with ``|u| <= 1`` and ``|x_i| <= 10``. Mode 0 is ``x_1 >= 0`` (``H_0 = [-1, 0]``,
    ``h_0 = 0``), mode 1 is ``x_1 <= 0`` (``H_1 = [1, 0]``, ``h_1 = 0``); the
    boundary ``x_1 = 0`` goes to mode 0 by the lowest-index rule, which reproduces
    the strict ``x_1 < 0`` of mode 1. The origin is an equilibrium (``c_j = 0``);
    both modes are rotations by ``+-60 deg`` scaled by 0.8, so each ``A_j`` has
    spectral norm 0.8 and the open loop is stable. The regions are half-planes
    (the system is defined on all of R^2); the box ``|x_i| <= 10`` is the state
    constraint ``X`` of the MPC, ``Omega_j cap X`` its partition.
    """
    def rot(a: float) -> np.ndarray:
        return 0.8 * np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])

    system = PWASystem(
        A=np.stack([rot(np.pi / 3), rot(-np.pi / 3)]),
        B=np.stack([np.array([[0.0], [1.0]])] * 2),
        H=[np.array([[-1.0, 0.0]]), np.array([[1.0, 0.0]])],
        h=[np.zeros(1), np.zeros(1)],
    )
    return PWAExample(
        system=system, u_bounds=(-1.0, 1.0), x_bounds=(-10.0, 10.0),
        sources={"all": "Bemporad & Morari, Automatica 35(3), 1999 (the PWA example); "
                        "the thesis (Section 3.5) gives no PWA example"},
    )
