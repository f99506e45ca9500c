"""mesocrete: 2D mesoscale simulation of concrete in uniaxial compression.

The science core: specimen schema, Voronoi geometry with graded aggregates, the
rigid-body-spring network and its explicit dynamic-relaxation solver. It imports nothing
from the web layers (backend/, worker/).
"""

#: Part of every run's cache key (spec hash + version): raised whenever the solver's answer
#: to the same spec changes, so the archive never serves a result the code no longer gives.
#: 0.2.0: relaxation criterion relative to the peak reaction after the peak.
#: 0.3.0: solver.method 'implicit' (the explicit answers are unchanged).
__version__ = "0.5.0"

from .spec import SpecimenSpec  # noqa: E402
from .presets import preset, preset_names  # noqa: E402

__all__ = ["SpecimenSpec", "preset", "preset_names", "__version__"]
