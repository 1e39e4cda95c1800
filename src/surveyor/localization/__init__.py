"""Localization on a frozen map: AMCL (KLD-adaptive, augmented Monte Carlo localization).

Motion models (differential, omnidirectional, Ackermann), laser models (likelihood field,
beam), low-variance and KLD-adaptive resampling, particle clusters and the pose estimate.
"""

from surveyor.core.lazy_exports import attach as _attach

_EXPORTS = {
    "Amcl": "amcl",
    "AmclStats": "amcl",
    "ScanObservation": "amcl",
    "AmclOptions": "amcl_options",
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = _attach(__name__, _EXPORTS)
