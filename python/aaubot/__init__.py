"""AAU-BOT1, the Aalborg University biped, from Python.

The Rust core of the simulator (model, kinematics, IK, rigid-body dynamics, drives, friction,
ground contact, the static gait, the unscented Kalman filter and the controller of the thesis)
behind a small API. SI units throughout (m, rad, s, kg, N, N m, A).

- :class:`Config`: the one configuration (the web page's preset JSON, the ``--set`` keys).
- :func:`run`: one closed-loop run; the report as ``aaubot run --json`` writes it, plus
  ``state_hash`` (as ``aaubot run --hash`` prints it) and the telemetry as numpy columns.
- :class:`Model`: masses, tables, forward kinematics, CoM, ZMP, IK, M / V / G.
- :class:`Plant`: the simulated robot stepped with motor currents, its sensors read.
- :func:`search`: the gait search of Section 7.4.
- :mod:`aaubot.sweep`: many runs, serially, on local processes or on Ray.
- :mod:`aaubot.tune`: gain optimisation (CMA-ES) over scenarios and seeds.

Refused input raises :class:`ConfigError` (a ``ValueError``) whose ``key`` names the field.
"""

from ._aaubot import (  # noqa: F401
    Config,
    ConfigError,
    Model,
    Plant,
    __version__,
    run,
    scenarios,
    search,
)

__all__ = [
    "Config",
    "ConfigError",
    "Model",
    "Plant",
    "run",
    "scenarios",
    "search",
    "sweep",
    "tune",
    "__version__",
]


def __getattr__(name):
    # The sweep and tune modules load on first use: `import aaubot` stays quick and needs
    # neither Ray nor cma.
    if name in ("sweep", "tune"):
        import importlib

        return importlib.import_module(f"aaubot.{name}")
    raise AttributeError(f"module 'aaubot' has no attribute {name!r}")
