"""The Pyro programs of the table goal models: DoF, kinematic, composite (docs/design.md §1).

Each model is a pair of programs over one :class:`~goalbayes.models.goal_table
.LikelihoodTable` and the priors of its axes, with the same sites:

* ``*_grid(table, priors)``: every axis an enumerated ``Categorical`` over its grid indices
  (``priors[name]`` its ``(n_a,)`` probabilities; ``infer`` carries ``enumerate="parallel"``
  and the grid ``values``), for exact enumeration (the grid engine);
* the continuous program ``(table, priors)``: every axis a continuous latent
  (``priors[name]`` a distribution), the table's arrays interpolated multilinearly between
  grid points (a documented differentiable relaxation of the simulate-and-symbolise
  likelihood), for SVI and importance sampling.

Observed sites, all in ``pyro.plate("observations", n_swings)`` and scaled by the table's
tempering: ``"transitions"`` (``TransitionRows``, event ``(M, M)``; the DoF model),
``"hit"`` and ``"apex"`` (the turning points, :mod:`goalbayes.models.kinematic`), or all
three (the composite model). The registry (:mod:`goalbayes.models.registry`) declares which
program belongs to which model.

Pure: no I/O; imports only the engine.
"""

from __future__ import annotations

from collections.abc import Mapping

import pyro
import pyro.distributions as dist
import torch
from pyro import poutine
from pyro.ops.indexing import Vindex

from goalbayes.models.goal_table import LikelihoodTable, grid_sites, observe_transitions
from goalbayes.models.kinematic import observe_turning_points

__all__ = [
    "composite_model",
    "composite_model_grid",
    "goal_model",
    "goal_model_grid",
    "kinematic_model",
    "kinematic_model_grid",
]

DTYPE = torch.float64


def _latents(table: LikelihoodTable, priors: Mapping[str, dist.Distribution]) -> dict:
    """One continuous latent per axis, ``pyro.sample(name, priors[name])``."""
    return {name: pyro.sample(name, priors[name]) for name in table.axes}


def _turning_point_arrays(table: LikelihoodTable, idx: tuple) -> tuple:
    """``(hit_prob, mu, sd)`` of the turning-point table at the enumerated indices."""
    kin = table.kinematic
    arrays = [torch.as_tensor(a, dtype=DTYPE) for a in (kin.hit_prob, kin.mu, kin.sd)]
    return tuple(Vindex(a)[tuple(idx)] for a in arrays)


# --------------------------------------------------------------------------- DoF
def goal_model_grid(table: LikelihoodTable, priors: Mapping[str, torch.Tensor]) -> None:
    """Grid DoF model: enumerated axes; the observed site ``"transitions"``.

    Args:
        table: The likelihood table (concentrations on the grid, observed counts).
        priors: ``name -> (n_a,)`` prior probabilities of every axis.
    """
    idx = grid_sites(table, priors)
    observe_transitions(table, Vindex(torch.as_tensor(table.concentration, dtype=DTYPE))[idx])


def goal_model(table: LikelihoodTable, priors: Mapping[str, dist.Distribution]) -> None:
    """Continuous DoF model: the same observed site, its concentrations interpolated."""
    observe_transitions(table, table.interpolate(_latents(table, priors)))


# --------------------------------------------------------------------------- kinematic
def kinematic_model_grid(table: LikelihoodTable, priors: Mapping[str, torch.Tensor]) -> None:
    """Grid kinematic model: enumerated axes, ``"hit"`` and ``"apex"`` in the swing plate."""
    idx = grid_sites(table, priors)
    with pyro.plate("observations", table.n_obs), poutine.scale(scale=table.tempering):
        observe_turning_points(table.kinematic, *_turning_point_arrays(table, idx))


def kinematic_model(table: LikelihoodTable, priors: Mapping[str, dist.Distribution]) -> None:
    """Continuous kinematic model (interpolated turning-point table)."""
    q, mu, sd = table.kinematic.at(_latents(table, priors), table.axes)
    with pyro.plate("observations", table.n_obs), poutine.scale(scale=table.tempering):
        observe_turning_points(table.kinematic, q, mu, sd)


# --------------------------------------------------------------------------- composite
def composite_model_grid(table: LikelihoodTable, priors: Mapping[str, torch.Tensor]) -> None:
    """DoF and kinematic observations of the same swings, one enumerated program."""
    idx = grid_sites(table, priors)
    arrays = _turning_point_arrays(table, idx)
    conc = Vindex(torch.as_tensor(table.concentration, dtype=DTYPE))[tuple(idx)]
    observe_transitions(table, conc, extra=lambda: observe_turning_points(table.kinematic, *arrays))


def composite_model(table: LikelihoodTable, priors: Mapping[str, dist.Distribution]) -> None:
    """Continuous composite model."""
    values = _latents(table, priors)
    q, mu, sd = table.kinematic.at(values, table.axes)
    observe_transitions(
        table,
        table.interpolate(values),
        extra=lambda: observe_turning_points(table.kinematic, q, mu, sd),
    )
