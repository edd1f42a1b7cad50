"""thomas: robots that guide themselves by reducing uncertainty in their own representations.

Three capabilities, one subpackage each, on a shared information core:

- :mod:`thomas.information` -- entropy and mutual-information estimators, the proposal's
  bias/concentration bounds and significance tests valid on autocorrelated frame data.
- :mod:`thomas.selfdetect` -- which tracked features are *self*: I(M;D) > 0.
- :mod:`thomas.buttons` -- learning to detect and press doorbell buttons by uncertainty-driven
  exploration, built on :mod:`thomas.learning` (LWPR, visual model, visuospatial memory),
  :mod:`thomas.exploration` (strategies) and :mod:`thomas.vision` (patch features, tracking).
- :mod:`thomas.analysis` -- phase transitions in many runs' learning trajectories.

Around them: :mod:`thomas.sim` (the MuJoCo world) and :mod:`thomas.envs` (its Gymnasium
environments), :mod:`thomas.experiments` (recordings, sweeps, the demo), :mod:`thomas.io`
(readers, atomic writers, report tables).  Each subpackage re-exports its entry points in
``__all__`` (``from thomas.vision import patch_features``).  The core (information,
selfdetect, learning, analysis) imports without MuJoCo or Ray.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("thomas")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]
