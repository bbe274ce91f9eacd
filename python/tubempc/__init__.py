"""tubempc: real-time robust nonlinear MPC with ellipsoidal tubes, from Python.

The compiled module _tubempc binds the C++ library; this package adds the scenario as a dict,
the two controllers by name and the invariant set's matrices as arrays. docs/python.md is the
tutorial. A scenario (``config``) is None (the embedded default: the paper's quadrotor task),
the path of a TOML file, or a dict of TOML tables with the keys of docs/config.md (the
model's defaults for the keys not given). Bad input raises ValueError naming the key.
"""
import tomllib

import numpy as np

from ._tubempc import Controller, config_toml, merge, models, run, run_partial, tube_check
from ._tubempc import invariant_set as _invariant_set

__all__ = ["CeController", "Controller", "TubeController", "config", "config_toml", "merge",
           "models", "run", "run_campaign", "run_partial", "tube_check", "invariant_set"]


def config(source=None):
    """Every key of the scenario as a dict of TOML tables (docs/config.md)."""
    return tomllib.loads(config_toml(source))


class CeController(Controller):
    """Certainty-equivalent MPC of the scenario, initialised from task.x0."""

    def __init__(self, config=None):
        super().__init__("ce", config)


class TubeController(Controller):
    """Tube MPC of the scenario, started from task.x0 with its certified start tube."""

    def __init__(self, config=None):
        super().__init__("tube", config)


def invariant_set(config=None, *, grid=3, starts=40):
    """The robust invariant set E(x_ref, Q_ref) of the scenario's target and its law K_ref
    (docs/invariant.md): `tubempc invariant --json`'s dict, its vectors and matrices as arrays."""
    r = _invariant_set(config, grid=grid, starts=starts)
    for key in ("x_ref", "u_ref", "Q_ref_diag", "Q_ref", "K_ref"):
        if key in r:
            r[key] = np.array(r[key], dtype=float)
    return r


def run_campaign(*args, **kwargs):
    """A campaign on Dask: see tubempc.campaign.run_campaign."""
    from .campaign import run_campaign as campaign
    return campaign(*args, **kwargs)
