"""Operator choices by name: one registry per role, each entry one call signature.

The case file's allowed values (``config``), the time step's functions (``solver``) and the
von Neumann analysis (``stability``) all come from these registries, so a new operator is one
decorated function here (and its numba loop in ``operators``):

    @GRADIENTS.register("name", weights="kernel", radius="re_n", doc="...")
    def _my_gradient(x, p, sp, si, lc, n_rows, *_): ...   # *_: the surface normal

``weights`` and ``radius`` describe the operator's linearisation on the lattice for
``stability.symbols``: "mps" for W / r^2 weights normalised by n0 (Koshizuka & Oka 1996),
"kernel" for |W'| / r weights normalised by m0 = sum |W'| r; radius "re_n" or "re_lap".
PPE sources (``SOURCES``) have no lattice symbol of their own and register without weights
and radius.  Laplacians get a registry when a second one exists.
"""
from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass

import numpy as np

from . import operators as op
from .consistent import consistent_rows, gradient_consistent
from .freesurface import gradient_ghost


@dataclass(frozen=True)
class Scheme:
    name: str
    fn: Callable
    weights: str | None     # "mps" or "kernel": the lattice symbol (stability.py); None for
    radius: str | None      # "re_n" or "re_lap"     roles without one (PPE sources)
    doc: str


class Registry(Mapping[str, Scheme]):
    """Named operators of one role; ``signature`` says how the time step calls them."""

    def __init__(self, role: str, signature: str) -> None:
        self.role = role
        self.signature = signature
        self._items: dict[str, Scheme] = {}

    def register(self, name: str, *, doc: str, weights: str | None = None,
                 radius: str | None = None) -> Callable:
        if (weights, radius) != (None, None) and (weights not in ("mps", "kernel")
                                                  or radius not in ("re_n", "re_lap")):
            raise ValueError(f"{self.role} {name!r}: weights must be 'mps' or 'kernel' and "
                             f"radius 're_n' or 're_lap'")

        def add(fn: Callable) -> Callable:
            self._items[name] = Scheme(name, fn, weights, radius, doc)
            return fn
        return add

    def __getitem__(self, name: str) -> Scheme:
        try:
            return self._items[name]
        except KeyError:
            raise KeyError(f"unknown {self.role} {name!r}; registered: "
                           f"{', '.join(self._items)}") from None

    def __iter__(self) -> Iterator[str]:
        return iter(self._items)

    def __len__(self) -> int:
        return len(self._items)

    def choices(self) -> tuple[str, ...]:
        return tuple(self._items)


#: <grad p> at x* for the owned rows, from the short (re_n) list.
GRADIENTS = Registry("gradient", "fn(x, p, sp, si, lc, n_rows, surface_normal, presence) -> "
                                 "(n_rows, 2)")
#: <div u*> for the PPE source of the owned rows; ``ppe_div`` is the divergence ``ppe_rows``
#: computed from the Laplacian's pairs (at no extra cost).
DIVERGENCES = Registry("divergence", "fn(x, u, sp, si, lc, n_rows, ppe_div) -> (n_rows,)")


def _on_short_list(loop: Callable, norm: str) -> Callable:
    """Adapt a pair loop loop(x, f, indptr, indices, re, norm, n_rows) to the registries' call:
    the short list at re_n, normalised by the lattice constant ``norm`` ("n0" or "m0")."""
    def fn(x, f, sp, si, lc, n_rows, *_):
        return loop(x, f, sp, si, lc.re_n, getattr(lc, norm), n_rows, lc.kc)
    fn.__doc__ = loop.__doc__
    return fn


for _name, _loop, _weights, _doc in (
        ("min", op.gradient_min, "mps", "(p_j - p_min) r_ij / r^2 W (Koshizuka & Oka 1996)"),
        ("sum", op.gradient_sym, "mps", "(p_i + p_j) r_ij / r^2 W (seed paper eq. 4)"),
        ("kernel", op.gradient_kernel, "kernel", "(p_j - p_min) r_ij / r |W'| / m0"),
        ("corrected", op.gradient_corrected, "kernel",
         "M_i^-1 sum_j (p_j - p_min) r_ij |W'| / r (renormalised kernel gradient)")):
    GRADIENTS.register(_name, weights=_weights, radius="re_n", doc=_doc)(
        _on_short_list(_loop, "m0" if _weights == "kernel" else "n0"))


@GRADIENTS.register("ghost", weights="kernel", radius="re_n",
                    doc="the kernel gradient with the neighbours missing from its support as "
                        "the linear ghosts of free_surface = \"linear\" (exact for a "
                        "hydrostatic field up to the surface)")
def _gradient_ghost(x, p, sp, si, lc, n_rows, *_):
    return gradient_ghost(x, p, sp, si, lc, n_rows)


@GRADIENTS.register("consistent", weights="kernel", radius="re_n",
                    doc="renormalised self-referenced kernel gradient, exact for linear fields "
                        "on any arrangement, with the p_min repulsion of the pressure less its "
                        "linear part and the linear ghosts at the surface (parmps.consistent: "
                        "still water's position stiffness no longer grows)")
def _gradient_consistent(x, p, sp, si, lc, n_rows, normal="kernel", presence=None, *_):
    return gradient_consistent(x, p, sp, si, lc, n_rows, normal, presence)


@GRADIENTS.register("linear", weights="kernel", radius="re_n",
                    doc="the consistent gradient without its p_min repulsion: exact for "
                        "linear fields, nothing else (for position_correction, which takes "
                        "over the repulsion's job of keeping particles apart)")
def _gradient_linear(x, p, sp, si, lc, n_rows, normal="kernel", presence=None, *_):
    return consistent_rows(x, p, sp, si, lc, n_rows, repulsion=False, normal=normal,
                           presence=presence)[0]


@DIVERGENCES.register("laplacian", weights="mps", radius="re_lap",
                      doc="MPS form at re_laplacian, the PPE operator's pairs")
def _divergence_laplacian(x, u, sp, si, lc, n_rows, ppe_div):
    return ppe_div


for _name, _loop, _weights, _doc in (
        ("density", op.divergence, "mps", "MPS form at re_density"),
        ("kernel", op.divergence_kernel, "kernel",
         "|W'| weights at re_density: the rate of change of n"),
        ("renormalised", op.divergence_renormalised, "kernel",
         "tr(B M^-1), |W'| / r weights at re_density: exact for linear u on any arrangement")):
    DIVERGENCES.register(_name, weights=_weights, radius="re_n", doc=_doc)(
        _on_short_list(_loop, "m0" if _weights == "kernel" else "n0"))


#: PPE source of the owned rows from <div u*> and n* (before the row scaling of ``ppe_rows``).
SOURCES = Registry("source", "fn(div, nd, n0, gamma, rho, dt) -> (n_rows,)")


@SOURCES.register("mixed", doc="Lee et al. (2011), seed eq. 7: (1 - gamma) rho / dt <div u*> - "
                               "gamma rho / dt^2 (n* - n0) / n0")
def _source_mixed(div, nd, n0, gamma, rho, dt):
    return ((1 - gamma) * rho / dt * div
            - gamma * rho / dt ** 2 * (nd - n0) / n0)


@SOURCES.register("ecs", doc="mixed source plus the error-compensating terms of Khayyer & Gotoh "
                             "(2011): the weights grow by the instantaneous errors |eps| and "
                             "|dt div u*|")
def _source_ecs(div, nd, n0, gamma, rho, dt):
    """Khayyer & Gotoh (2011, Appl. Ocean Res. 33, 'Enhancement of stability and accuracy of
    the MPS method by introducing an error-compensating source term'), written with our mixed
    source: with eps = (n* - n0) / n0,

        (1 - gamma + |eps|) rho / dt <div u*> - (gamma + |dt <div u*>|) rho / dt^2 eps.

    The added terms are their ECS: the divergence term weighted by the density error and the
    density term weighted by the instantaneous rate of density change (here dt <div u*>, the
    rate up to the lattice factor m0 / (D n0) of the kernel divergence), so the density term
    acts where and when the error is being made rather than at a fixed gamma.  gamma = 0 is
    their HS + ECS source."""
    eps = (nd - n0) / n0
    return ((1 - gamma + np.abs(eps)) * rho / dt * div
            - (gamma + np.abs(dt * div)) * rho / dt ** 2 * eps)
