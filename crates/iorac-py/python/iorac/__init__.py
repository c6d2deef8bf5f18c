"""iorac: robust adaptive control (IO-RAC) of rehabilitation exoskeletons and multibody robots.

The Rust library behind the ``iorac`` command, from Python, numpy arrays in and out:

* :class:`Model` -- a URDF or TOML model (trees, and closed chains with ``[reduction]``):
  ``M(q)``, ``C(q, qdot)``, ``g(q)``, inverse dynamics, the Slotine-Li torque, the
  regressor ``Y`` (``Y @ parameters = tau``, Eq. 16), frame poses and Jacobians, and the
  closed-chain reduction ``T``, ``M_r``, ``h_r`` (Eq. 23); one state or a batch.
* :class:`PlantView` -- the plant view of Eqs. (15b)-(16): ``J_p^T p_hat + u_f`` and
  ``J_p`` of the uncertain parameters of a model file or a scenario.
* :class:`Scenario` -- a scenario file (``scenarios/*.toml``), a TOML text or a dict.
* :class:`Controller` -- the controller of a feedback variant; :meth:`Controller.step`
  returns a :class:`ControlOutput` (``u``, ``u_b``, ``p_hat``, ``xi``, ...).
* :class:`Plant` -- the simulated true system, stepped by RK4.
* :func:`run` -- a whole scenario, as ``iorac run``; a :class:`RunResult` of numpy arrays
  (and a pandas DataFrame with :meth:`RunResult.to_dataframe`).

Errors of the library are :class:`IoracError` with its messages; wrong array shapes are
``ValueError``.

>>> import iorac
>>> model = iorac.Model.from_urdf("crates/iorac-cli/tests/data/arm3.urdf")
>>> model.inertia_matrix([0.4, -1.1, 0.7]).shape
(3, 3)
"""

import json as _json
import os as _os

from ._iorac import (
    ControlOutput,
    Controller,
    IoracError,
    Model,
    Plant,
    PlantView,
    Scenario,
    __version__,
)
from ._iorac import run_scenario as _run_scenario

__all__ = [
    "ControlOutput",
    "Controller",
    "IoracError",
    "Model",
    "Plant",
    "PlantView",
    "RunResult",
    "Scenario",
    "__version__",
    "run",
    "scenario_from_dict",
]


def scenario_from_dict(tables, base_dir=".", seed=None):
    """A :class:`Scenario` from Python objects: ``tables`` is the scenario file's TOML as
    dicts and lists (``{"name": ..., "models": {"plant": ...}, "timing": {...},
    "blocks": [{...}], "controller": {...}, ...}``); model paths are relative to
    ``base_dir``. The same checks and messages as for a file apply."""
    return Scenario.from_json(_json.dumps(tables), base_dir=_os.fspath(base_dir), seed=seed)


class RunResult:
    """The time series of a scenario run (every plant sample), as numpy arrays.

    ``columns`` maps the column names of ``timeseries.csv`` to 1-D arrays: the shared
    ``t``, ``r.<c>``, ``rdot.<c>`` (and ``w.<motor>``), then per feedback variant
    ``<run>.q.<joint>``, ``<run>.qdot.<joint>``, ``<run>.p_hat.<parameter>``,
    ``<run>.u.<motor>``, ``<run>.u_b.<motor>``. ``result["iorac.q.q1"]`` is a column,
    ``result.run("iorac")`` the columns of one variant without its prefix."""

    def __init__(self, raw):
        self.scenario = raw["scenario"]
        self.columns = dict(raw["columns"])
        self.runs = list(raw["runs"])
        self.final_estimates = dict(raw["final_estimates"])

    @property
    def t(self):
        """Sample times (s)."""
        return self.columns["t"]

    def __getitem__(self, name):
        return self.columns[name]

    def __contains__(self, name):
        return name in self.columns

    def __len__(self):
        return len(self.columns["t"]) if "t" in self.columns else 0

    def keys(self):
        """Column names."""
        return self.columns.keys()

    def run(self, name):
        """The columns of feedback variant ``name``, without the ``<name>.`` prefix."""
        if name not in self.runs:
            raise KeyError(f"no run '{name}' (the result has: {', '.join(self.runs)})")
        prefix = name + "."
        return {k[len(prefix):]: v for k, v in self.columns.items() if k.startswith(prefix)}

    def to_dataframe(self):
        """All columns as a pandas DataFrame indexed by ``t`` (needs pandas)."""
        try:
            import pandas as pd
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError("RunResult.to_dataframe needs pandas: pip install pandas") from e
        frame = pd.DataFrame(self.columns)
        return frame.set_index("t")

    def __repr__(self):
        return f"RunResult('{self.scenario}', runs={self.runs}, samples={len(self)})"


def run(scenario, *, seed=None, jobs=1):
    """Simulates every feedback variant of ``scenario`` (a :class:`Scenario` or the path
    of a scenario file) as ``iorac run`` does, on up to ``jobs`` threads; ``seed``
    replaces the scenario's seed. Returns a :class:`RunResult`. A run that fails (a
    diverging loop) raises :class:`IoracError` with its time and usual cause."""
    if not isinstance(scenario, Scenario):
        scenario = _os.fspath(scenario)
    return RunResult(_run_scenario(scenario, seed=seed, jobs=jobs))
